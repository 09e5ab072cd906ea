// Removal of the shared-memory segments that Fast DDS processes leave behind when they die.
//
// Every participant with the SHM transport maps a segment in /dev/shm (64 MiB with the
// deploy/dds profiles) and opens ports there. Fast DDS unlinks them on a clean exit,
// but a process that is killed (kill -9, OOM, a crash) leaves them, and /dev/shm is
// RAM: a long-lived machine where workers die now and then fills its memory with dead
// segments until nothing else can run. Fast DDS marks a live owner by holding an
// exclusive flock(2) on the file's "_el" companion for as long as the process lives;
// the kernel drops that lock when the process dies, however it dies.
//
// Contract:
//   - A segment "fastrtps_<16 hex>" is removed only when its "_el" lock file can be
//     locked exclusively (its owner is dead) AND the lock file is at least `min_age`
//     old. The age bound closes the window between a starting process creating the
//     file and taking its lock. Removal unlinks the segment and its lock file; a live
//     process that still maps the segment keeps its mapping (the memory is freed when
//     the last one unmaps it), and nobody writes to it again, its owner being dead.
//   - Ports ("fastrtps_port<N>") are never removed. Port numbers are reused: the next
//     participant on that number takes over the dead owner's files in place, while live
//     peers that sent to the dead owner may still map them. An unlinked port could leave
//     those peers writing to memory nobody reads. They are small (52 KiB); Fast DDS
//     reclaims a zombie port when it opens that number again, with the same hazard,
//     which is why participants draw their ids (participant.cc): a restarted process
//     rarely opens its dead predecessor's port. A domain holds at most two ports per id.
//   - Files it cannot inspect are left alone. Never throws; never blocks (non-blocking
//     lock attempts only).
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace wla3::dds {

struct ShmCleanup {
  int segments_removed = 0;
  uint64_t bytes_freed = 0;  // allocated bytes of the removed segments
};

// One pass over `dir` (default /dev/shm).
ShmCleanup RemoveDeadFastDdsFiles(const std::string& dir = "/dev/shm",
                                  std::chrono::seconds min_age = std::chrono::seconds(60));

// RemoveDeadFastDdsFiles once per process (Participant::Create calls it before the
// first participant). What it freed is logged at debug level only: the CLI's stderr
// is part of what scripts parse, and a cleanup is not news to them.
void RemoveDeadFastDdsFilesOnce();

}  // namespace wla3::dds
