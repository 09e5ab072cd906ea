// A mapping of its own of the shared-memory file behind a pointer, so that what the
// pointer shows stays readable when the mapping it came from goes away.
//
// Why: a chunk received over Fast DDS data-sharing lies in the sending writer's pool, a
// file under /dev/shm that Fast DDS maps into the reader, and Fast DDS 2.9 unmaps that
// pool as soon as the writer is gone (deleted after its linger, or its process killed
// and its lease over), under any sample the reader still holds: reading it then was a
// SIGSEGV. Read through this mapping instead, the same pages stay mapped until the
// stream lets go of them, whatever Fast DDS does with its own mapping. Nothing is copied.
//
//   StableMapping m;
//   Expected<const void*> own = m.Translate(loaned, bytes);  // same bytes, own mapping
//
// Thread-safety: not thread-safe; one per stream, used by the thread that receives.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "wla3/common/status.h"

namespace wla3::collective {

class StableMapping {
 public:
  StableMapping() = default;
  ~StableMapping();
  StableMapping(const StableMapping&) = delete;
  StableMapping& operator=(const StableMapping&) = delete;

  // The address of [p, p + bytes) in this object's mapping of the file mapped at p. Maps
  // that file (the whole mapping that contains p, read-only) the first time, and again,
  // in place of the last one, when p lies outside what is mapped. REQUIRES: nothing this
  // object returned before is still in use when p lies outside it. Errors: NotFound (p
  // is not inside a mapping of a file under /dev/shm), IoError (opening or mapping it).
  Expected<const void*> Translate(const void* p, size_t bytes);

  // The file mapped now ("" when none).
  const std::string& file() const { return file_; }

 private:
  void Unmap();

  uintptr_t source_start_ = 0;  // the mapping p came from
  uintptr_t source_end_ = 0;
  void* own_ = nullptr;  // this object's mapping of the same pages
  size_t own_bytes_ = 0;
  std::string file_;
};

}  // namespace wla3::collective
