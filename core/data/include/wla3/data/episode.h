// Episode files: one HDF5 file per episode, keys and layouts of AgiBot World's
// proprio_stats.h5 where they describe the same thing (DESIGN.md §7; every key is
// documented in docs/data-format.md, with AgiBot World's name beside it).
//
// Writing:
//   data::Episode ep;
//   ep.attrs = {.embodiment = "agibot_g1", .family = "g1", ...};
//   ep.num_steps = T;
//   ep.arrays[data::kStateJointPosition] = {{T, 14}, values};
//   ep.images["head"] = {{T, H, W, 3}, pixels};
//   WLA3_RETURN_IF_ERROR(data::WriteEpisode("ep.h5", ep));
//
// Reading (for training):
//   WLA3_ASSIGN_OR_RETURN(auto r, data::EpisodeReader::Open("ep.h5"));
//   if (r.Has(data::kStateJointPosition)) { auto q = r.ReadFloat(data::kStateJointPosition); }
//   for (const auto& cam : r.Cameras()) { auto frame = r.ReadImageFrame(cam, t); }
//
// A modality an embodiment does not have is absent from the file, never zero-filled
// (human episodes have no state or action keys at all). Padding to the 32-D
// interfaces happens at load time, in the dataset code, not here.
//
// This library has no MuJoCo or DDS dependency; HDF5 stays inside its .cc files.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::data {

// Dataset keys (paths inside the file).
inline constexpr const char* kStateJointPosition = "state/joint/position";          // T×14 rad
inline constexpr const char* kStateEffectorPosition = "state/effector/position";    // T×E m
inline constexpr const char* kStateEndPosition = "state/end/position";              // T×E×3 m
inline constexpr const char* kStateEndOrientation = "state/end/orientation";        // T×E×4 xyzw
inline constexpr const char* kStateWaistPosition = "state/waist/position";          // T×2 rad, m
inline constexpr const char* kStateHeadPosition = "state/head/position";            // T×2 rad
inline constexpr const char* kActionJointPosition = "action/joint/position";        // T×14 rad
inline constexpr const char* kActionEffectorPosition = "action/effector/position";  // T×2 m
// The manipulated object's centre in the world frame, as the simulator knows it: a
// training-only target (GPM `locate_object`), never a policy input. Optional.
inline constexpr const char* kObjectPosition = "object/position";                   // T×3 m
inline constexpr const char* kTimestamp = "timestamp";                              // T s
inline constexpr const char* kPrimitiveLabel = "primitive/label";                   // T uint8
inline constexpr const char* kImagesGroup = "observations/images";  // /<camera>: T×H×W×3
inline constexpr const char* kDepthGroup = "observations/depth";    // /<camera>: T×H×W mm
// 2: AgiBot World's layout: the body lift as state/waist/position (pitch rad, lift m) and
// quaternions x,y,z,w. 1 (read, never written): state/lift/position (lift m) and
// quaternions w,x,y,z; EpisodeReader presents such a file in the layout of 2.
inline constexpr int kFormatVersion = 2;

// Root attributes of an episode file.
struct EpisodeAttributes {
  std::string embodiment;   // embodiment profile: "agibot_g1", "human_hand", "umi_gripper"
  std::string family;       // data family: "g1", "human", "umi"
  std::string instruction;  // English task instruction
  std::string task;         // e.g. "eraser"
  std::string setting;      // "standard", "spatial", "illumination", "background"
  std::string arm;          // acting arm ("left"/"right"), empty if not applicable
  double fps = 30;          // control and camera rate, Hz
  bool success = false;     // the episode reached its goal
  // The recording stops, by request, after a fixed number of steps and before the task's
  // end (a prefix such as reach and grasp). Its steps are demonstration steps; its
  // `success` is false and says nothing about the demonstrator. Optional in files
  // (absent: false).
  bool partial = false;
  // > 0: the scripted expert took over at this control step of a policy's episode in
  // the same scene, and the recording starts there (a correction from a state the policy
  // reached, for DAgger-style training; `wla3-g1sim run --takeover`). 0: the recording
  // starts at the scene's initial state. Optional in files (absent: 0).
  int64_t takeover_step = 0;
  int64_t seed = 0;         // scene seed (reproduces the episode in the simulator)
  // The layout the file was written in (reading); WriteEpisode writes kFormatVersion's.
  int format_version = kFormatVersion;
};

// A dense row-major array: dims[0] is time for every per-step array.
template <typename T>
struct Array {
  std::vector<size_t> dims;
  std::vector<T> data;
  size_t size() const {
    size_t n = dims.empty() ? 0 : 1;
    for (size_t d : dims) n *= d;
    return n;
  }
  // Elements per time step (product of dims[1..]).
  size_t row_size() const { return dims.empty() || dims[0] == 0 ? 0 : size() / dims[0]; }
};

struct Episode {
  EpisodeAttributes attrs;
  int num_steps = 0;
  std::map<std::string, Array<float>> arrays;    // state/action/timestamp keys above
  std::map<std::string, Array<uint8_t>> images;  // camera -> T×H×W×3 RGB
  std::map<std::string, Array<uint16_t>> depth;  // camera -> T×H×W depth in mm (0: none)
  Array<uint8_t> primitive;                      // T labels; empty dims = absent
  std::vector<std::string> primitive_names;      // label value -> name
};

struct WriteOptions {
  int deflate_level = 4;  // 0..9 for image and depth chunks; Default: 4
  Status Validate() const;
};

// Writes `episode` to `path` atomically (a temporary file renamed into place), so a
// crashed writer never leaves a half-written episode under the final name. Fails with
// InvalidArgument if an array's first dimension differs from num_steps.
Status WriteEpisode(const std::string& path, const Episode& episode,
                    const WriteOptions& options = {});

// Read access to one episode file. Movable, not copyable; closes the file on
// destruction. Not thread-safe (HDF5 without thread-safety is process-global).
class EpisodeReader {
 public:
  // Opens the file and reads its attributes. NotFound, IoError, or Corruption naming
  // what is wrong (not HDF5, truncated, missing attribute).
  static Expected<EpisodeReader> Open(const std::string& path);
  EpisodeReader(EpisodeReader&& other) noexcept;
  EpisodeReader& operator=(EpisodeReader&& other) noexcept;
  EpisodeReader(const EpisodeReader&) = delete;
  EpisodeReader& operator=(const EpisodeReader&) = delete;
  ~EpisodeReader();

  const EpisodeAttributes& attributes() const { return attrs_; }
  int num_steps() const { return num_steps_; }
  const std::string& path() const { return path_; }

  // Every dataset key in the file ("state/joint/position", "observations/images/head"),
  // in the current layout whatever the file's format_version: a version-1 file's
  // state/lift/position is listed and read as state/waist/position (pitch 0, lift), and
  // its w,x,y,z quaternions are read as x,y,z,w.
  const std::vector<std::string>& Keys() const { return keys_; }
  bool Has(const std::string& key) const;
  std::vector<std::string> Cameras() const;       // names under observations/images
  std::vector<std::string> DepthCameras() const;  // names under observations/depth
  // Shape of a dataset; NotFound if absent.
  Expected<std::vector<size_t>> Shape(const std::string& key) const;

  Expected<Array<float>> ReadFloat(const std::string& key) const;
  Expected<Array<uint8_t>> ReadImages(const std::string& camera) const;
  // One frame (H×W×3) of a camera, read without loading the whole stream.
  Expected<Array<uint8_t>> ReadImageFrame(const std::string& camera, int t) const;
  Expected<Array<uint16_t>> ReadDepth(const std::string& camera) const;
  // Labels and their names (from the dataset's "names" attribute); NotFound if absent.
  Expected<Array<uint8_t>> ReadPrimitives(std::vector<std::string>* names = nullptr) const;

 private:
  EpisodeReader() = default;
  int64_t file_ = -1;  // hid_t
  std::string path_;
  EpisodeAttributes attrs_;
  int num_steps_ = 0;
  std::vector<std::string> keys_;
};

// Reads everything into memory.
Expected<Episode> ReadEpisode(const std::string& path);

struct ValidationReport {
  std::vector<std::string> problems;  // empty when the file is valid
  std::vector<std::string> summary;   // one line per stream: key, shape, range
  bool ok() const { return problems.empty(); }
};

// Checks an episode file completely: it opens; the attributes are present and valid;
// the streams its family requires are present and those it must not have are absent;
// every array has num_steps rows and the documented shape; every byte reads back
// (catches truncation and corrupted chunks); floats are finite; labels are in range.
ValidationReport ValidateEpisodeFile(const std::string& path);

}  // namespace wla3::data
