#include "wla3/catalogue/embodiment.h"

namespace wla3::catalogue {

int CameraSlot(std::string_view camera) {
  for (int s = 0; s < kNumCameraSlots; ++s)
    if (camera == kCameraSlotNames[s]) return s;
  return -1;
}

int EmbodimentIndex(std::string_view embodiment) {
  for (int e = 0; e < kNumEmbodiments; ++e)
    if (embodiment == kEmbodimentNames[e]) return e;
  return -1;
}

}  // namespace wla3::catalogue
