#include "wla3/models/gpm/interface.h"

#include "wla3/catalogue/embodiment.h"

namespace wla3::models::gpm {

int NativeActionDim(const std::string& e) {
  switch (catalogue::EmbodimentIndex(e)) {
    case 0:
      return 16;
    case 1:
      return 0;
    case 2:
      return 8;
  }
  return -1;
}

int NativeStateDim(const std::string& e) { return NativeActionDim(e); }

}  // namespace wla3::models::gpm
