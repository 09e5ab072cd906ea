#include "wla3/nn/checkpoint.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include "wla3/common/hash.h"

namespace wla3::nn {
namespace {

// The most elements a parameter of a checkpoint may have (2^40 floats: 4 TiB).
constexpr int64_t kMaxElements = int64_t{1} << 40;
constexpr char kMagic[8] = {'W', 'L', 'A', '3', 'C', 'K', 'P', 'T'};

constexpr uint32_t Tag(const char (&s)[5]) {
  return uint32_t(uint8_t(s[0])) | uint32_t(uint8_t(s[1])) << 8 | uint32_t(uint8_t(s[2])) << 16 |
         uint32_t(uint8_t(s[3])) << 24;
}
constexpr uint32_t kHead = Tag("HEAD"), kParm = Tag("PARM"), kAdam = Tag("ADAM"),
                   kEma = Tag("EMA_"), kStat = Tag("STAT"), kEnd = Tag("END_");

std::string TagName(uint32_t tag) {
  std::string s(4, '?');
  for (int i = 0; i < 4; ++i) {
    const char c = char((tag >> (8 * i)) & 0xff);
    s[size_t(i)] = (c >= 32 && c < 127) ? c : '?';
  }
  return s;
}

// Appends little-endian values (this code runs on little-endian x86-64 and ARM64).
class Writer {
 public:
  template <typename T>
  void Put(const T& v) {
    out_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void PutString(const std::string& s) {
    Put(uint64_t(s.size()));
    out_.append(s);
  }
  void PutFloats(const float* p, size_t n) {
    out_.append(reinterpret_cast<const char*>(p), n * sizeof(float));
  }
  std::string& str() { return out_; }

 private:
  std::string out_;
};

// Bounds-checked reads; every failure names the section and what was expected.
class Reader {
 public:
  Reader(std::string_view data, std::string what) : data_(data), what_(std::move(what)) {}
  template <typename T>
  Status Get(T* v) {
    if (data_.size() - pos_ < sizeof(T)) return Short(sizeof(T));
    std::memcpy(v, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return Status::Ok();
  }
  Status GetString(std::string* s) {
    uint64_t n = 0;
    WLA3_RETURN_IF_ERROR(Get(&n));
    if (n > data_.size() - pos_) return Short(n);
    s->assign(data_.data() + pos_, size_t(n));
    pos_ += size_t(n);
    return Status::Ok();
  }
  Status GetFloats(std::vector<float>* v, uint64_t n) {
    if (n > (data_.size() - pos_) / sizeof(float)) return Short(n * sizeof(float));
    v->resize(size_t(n));
    std::memcpy(v->data(), data_.data() + pos_, size_t(n) * sizeof(float));
    pos_ += size_t(n) * sizeof(float);
    return Status::Ok();
  }
  Status ExpectEnd() const {
    if (pos_ != data_.size()) {
      return Status::Corruption(what_ + ": " + std::to_string(data_.size() - pos_) +
                                " unexpected trailing bytes");
    }
    return Status::Ok();
  }

 private:
  Status Short(uint64_t want) const {
    return Status::Corruption(what_ + ": needs " + std::to_string(want) + " more bytes at " +
                              std::to_string(pos_) + ", has " +
                              std::to_string(data_.size() - pos_));
  }
  std::string_view data_;
  std::string what_;
  size_t pos_ = 0;
};

void PutSection(std::string& file, uint32_t tag, const std::string& payload) {
  Writer w;
  w.Put(tag);
  w.Put(uint64_t(payload.size()));
  file += w.str();
  file += payload;
  Writer h;
  h.Put(Hash64(payload.data(), payload.size()));
  file += h.str();
}

// Everything a checkpoint holds, parsed and checksum-verified.
struct Parsed {
  uint32_t version = 0;
  std::string model_config;
  uint64_t arena_size = 0;
  std::vector<ParamInfo> params;
  std::vector<float> params_data;
  bool has_adam = false;
  int64_t adam_step = 0, adam_skipped = 0;
  std::vector<float> adam_m, adam_v;
  bool has_ema = false;
  float ema_decay = 0.0f;
  std::vector<float> ema_values;
  TrainingState state;
};

Status ParseHead(std::string_view payload, Parsed* p) {
  Reader r(payload, "section HEAD");
  WLA3_RETURN_IF_ERROR(r.GetString(&p->model_config));
  WLA3_RETURN_IF_ERROR(r.Get(&p->arena_size));
  uint32_t count = 0;
  WLA3_RETURN_IF_ERROR(r.Get(&count));
  if (count > payload.size())
    return Status::Corruption("section HEAD: parameter count " + std::to_string(count) +
                              " is impossible");
  for (uint32_t i = 0; i < count; ++i) {
    ParamInfo info;
    WLA3_RETURN_IF_ERROR(r.GetString(&info.name));
    uint32_t rank = 0;
    WLA3_RETURN_IF_ERROR(r.Get(&rank));
    if (rank > uint32_t(tensor::kMaxRank)) {
      return Status::Corruption("section HEAD: parameter " + info.name + " has rank " +
                                std::to_string(rank));
    }
    int64_t dims[tensor::kMaxRank] = {};
    int64_t elements = 1;  // bounded as it grows: Shape::numel must not overflow
    for (uint32_t d = 0; d < rank; ++d) {
      WLA3_RETURN_IF_ERROR(r.Get(&dims[d]));
      if (dims[d] < 0 || dims[d] > kMaxElements) {
        return Status::Corruption("section HEAD: parameter " + info.name + " has dim " +
                                  std::to_string(dims[d]));
      }
      if (__builtin_mul_overflow(elements, dims[d], &elements) || elements > kMaxElements) {
        return Status::Corruption("section HEAD: parameter " + info.name +
                                  " has more than 2^40 elements");
      }
    }
    info.shape = Shape(dims, int(rank));
    uint64_t offset = 0, size = 0;
    uint8_t decay = 0;
    WLA3_RETURN_IF_ERROR(r.Get(&offset));
    WLA3_RETURN_IF_ERROR(r.Get(&size));
    WLA3_RETURN_IF_ERROR(r.Get(&decay));
    info.offset = size_t(offset);
    info.size = size_t(size);
    info.decay = decay != 0;
    if (size != uint64_t(info.shape.numel()) || offset > p->arena_size ||
        size > p->arena_size - offset) {
      return Status::Corruption("section HEAD: parameter " + info.name + " (offset " +
                                std::to_string(offset) + ", size " + std::to_string(size) +
                                ") does not fit the arena of " + std::to_string(p->arena_size));
    }
    p->params.push_back(std::move(info));
  }
  return r.ExpectEnd();
}

Status ParseStat(std::string_view payload, Parsed* p) {
  Reader r(payload, "section STAT");
  WLA3_RETURN_IF_ERROR(r.Get(&p->state.step));
  uint64_t n = 0;
  WLA3_RETURN_IF_ERROR(r.Get(&n));
  if (n > payload.size() / 8)
    return Status::Corruption("section STAT: RNG state length " + std::to_string(n) +
                              " is impossible");
  p->state.rng_state.resize(size_t(n));
  for (auto& w : p->state.rng_state) WLA3_RETURN_IF_ERROR(r.Get(&w));
  WLA3_RETURN_IF_ERROR(r.GetString(&p->state.data_cursor));
  return r.ExpectEnd();
}

Expected<Parsed> ReadAndVerify(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return Status::NotFound("checkpoint " + path + ": cannot open (" + std::strerror(errno) + ")");
  }
  std::ostringstream buf;
  buf << in.rdbuf();
  const std::string file = buf.str();
  auto fail = [&](Status s) { return s.WithContext("checkpoint " + path); };
  if (file.size() < 16 || std::memcmp(file.data(), kMagic, 8) != 0) {
    return fail(Status::Corruption(file.size() < 16 ? "truncated: shorter than the file header"
                                                    : "not a wla3 checkpoint (bad magic)"));
  }
  Parsed p;
  uint32_t sections = 0;
  std::memcpy(&p.version, file.data() + 8, 4);
  std::memcpy(&sections, file.data() + 12, 4);
  if (p.version != kCheckpointVersion) {
    return fail(Status::FailedPrecondition("format version " + std::to_string(p.version) +
                                           ", this build reads version " +
                                           std::to_string(kCheckpointVersion)));
  }
  size_t pos = 16;
  std::map<uint32_t, std::string_view> found;
  uint32_t last_tag = 0;
  for (uint32_t i = 0; i < sections; ++i) {
    const std::string where = "section " + std::to_string(i);
    if (file.size() - pos < 12) {
      return fail(Status::Corruption("truncated: " + where + " header missing at byte " +
                                     std::to_string(pos)));
    }
    uint32_t tag = 0;
    uint64_t len = 0;
    std::memcpy(&tag, file.data() + pos, 4);
    std::memcpy(&len, file.data() + pos + 4, 8);
    pos += 12;
    if (len > file.size() - pos || file.size() - pos - len < 8) {
      return fail(Status::Corruption("truncated: " + where + " (" + TagName(tag) + ") needs " +
                                     std::to_string(len + 8) + " bytes at byte " +
                                     std::to_string(pos) + ", file has " +
                                     std::to_string(file.size() - pos)));
    }
    const std::string_view payload(file.data() + pos, size_t(len));
    uint64_t stored = 0;
    std::memcpy(&stored, file.data() + pos + len, 8);
    pos += size_t(len) + 8;
    if (Hash64(payload.data(), payload.size()) != stored) {
      return fail(Status::Corruption("checksum mismatch in " + where + " (" + TagName(tag) +
                                     "): the data is damaged"));
    }
    if (tag != kHead && tag != kParm && tag != kAdam && tag != kEma && tag != kStat &&
        tag != kEnd) {
      return fail(Status::Corruption(where + " has unknown tag " + TagName(tag)));
    }
    if (found.count(tag)) return fail(Status::Corruption("section " + TagName(tag) + " repeated"));
    if (i == 0 && tag != kHead) return fail(Status::Corruption("first section is not HEAD"));
    found[tag] = payload;
    last_tag = tag;
  }
  if (last_tag != kEnd || sections == 0) {
    return fail(Status::Corruption("truncated or damaged: no END_ section at the end"));
  }
  if (pos != file.size()) {
    return fail(
        Status::Corruption(std::to_string(file.size() - pos) + " bytes after the END_ section"));
  }
  for (uint32_t need : {kHead, kParm, kStat}) {
    if (!found.count(need)) return fail(Status::Corruption("missing section " + TagName(need)));
  }
  if (Status s = ParseHead(found[kHead], &p); !s.ok()) return fail(s);
  {
    Reader r(found[kParm], "section PARM");
    if (Status s = r.GetFloats(&p.params_data, p.arena_size); !s.ok()) return fail(s);
    if (Status s = r.ExpectEnd(); !s.ok()) return fail(s);
  }
  if (found.count(kAdam)) {
    Reader r(found[kAdam], "section ADAM");
    p.has_adam = true;
    Status s = r.Get(&p.adam_step);
    if (s.ok()) s = r.Get(&p.adam_skipped);
    if (s.ok()) s = r.GetFloats(&p.adam_m, p.arena_size);
    if (s.ok()) s = r.GetFloats(&p.adam_v, p.arena_size);
    if (s.ok()) s = r.ExpectEnd();
    if (!s.ok()) return fail(s);
  }
  if (found.count(kEma)) {
    Reader r(found[kEma], "section EMA_");
    p.has_ema = true;
    Status s = r.Get(&p.ema_decay);
    if (s.ok()) s = r.GetFloats(&p.ema_values, p.arena_size);
    if (s.ok()) s = r.ExpectEnd();
    if (!s.ok()) return fail(s);
  }
  if (Status s = ParseStat(found[kStat], &p); !s.ok()) return fail(s);
  return p;
}

Status WriteFileAtomically(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    return Status::IoError("checkpoint " + path + ": cannot create " + tmp + " (" +
                           std::strerror(errno) + ")");
  }
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string err = std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      return Status::IoError("checkpoint " + path + ": write to " + tmp + " failed (" + err + ")");
    }
    done += size_t(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    return Status::IoError("checkpoint " + path + ": flushing " + tmp + " failed (" + err + ")");
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    return Status::IoError("checkpoint " + path + ": rename from " + tmp + " failed (" + err + ")");
  }
  // Make the rename itself durable.
  const size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash + 1);
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return Status::Ok();
}

}  // namespace

Status SaveCheckpoint(const std::string& path, const std::string& model_config,
                      const ParameterArena& arena, const TrainingState& state,
                      const CheckpointParts& parts) {
  const uint64_t n = arena.size();
  std::string file(kMagic, 8);
  Writer top;
  top.Put(kCheckpointVersion);
  const uint32_t sections = 4 + (parts.optimizer ? 1 : 0) + (parts.ema ? 1 : 0);
  top.Put(sections);
  file += top.str();
  {
    Writer w;
    w.PutString(model_config);
    w.Put(n);
    w.Put(uint32_t(arena.params().size()));
    for (const ParamInfo& p : arena.params()) {
      w.PutString(p.name);
      w.Put(uint32_t(p.shape.rank()));
      for (int d = 0; d < p.shape.rank(); ++d) w.Put(int64_t(p.shape.dim(d)));
      w.Put(uint64_t(p.offset));
      w.Put(uint64_t(p.size));
      w.Put(uint8_t(p.decay ? 1 : 0));
    }
    PutSection(file, kHead, w.str());
  }
  {
    Writer w;
    w.PutFloats(arena.data(), n);
    PutSection(file, kParm, w.str());
  }
  if (parts.optimizer) {
    const AdamW& o = *parts.optimizer;
    if (o.m().size() != n) {
      return Status::InvalidArgument("checkpoint " + path +
                                     ": the optimiser belongs to another arena");
    }
    Writer w;
    w.Put(o.step());
    w.Put(o.skipped_steps());
    w.PutFloats(o.m().data(), n);
    w.PutFloats(o.v().data(), n);
    PutSection(file, kAdam, w.str());
  }
  if (parts.ema) {
    if (parts.ema->values().size() != n) {
      return Status::InvalidArgument("checkpoint " + path + ": the EMA belongs to another arena");
    }
    Writer w;
    w.Put(parts.ema->decay());
    w.PutFloats(parts.ema->values().data(), n);
    PutSection(file, kEma, w.str());
  }
  {
    Writer w;
    w.Put(state.step);
    w.Put(uint64_t(state.rng_state.size()));
    for (uint64_t v : state.rng_state) w.Put(v);
    w.PutString(state.data_cursor);
    PutSection(file, kStat, w.str());
  }
  PutSection(file, kEnd, "");
  return WriteFileAtomically(path, file);
}

Status LoadCheckpoint(const std::string& path, const std::string& model_config,
                      ParameterArena& arena, TrainingState* state, const LoadTargets& targets) {
  WLA3_ASSIGN_OR_RETURN(Parsed p, ReadAndVerify(path));
  auto mismatch = [&](const std::string& why) {
    return Status::FailedPrecondition("checkpoint " + path + " does not match this model: " + why);
  };
  if (p.model_config != model_config) {
    return mismatch("model config is \"" + p.model_config.substr(0, 200) + "\", expected \"" +
                    model_config.substr(0, 200) + "\"");
  }
  if (p.params.size() != arena.params().size()) {
    return mismatch(std::to_string(p.params.size()) + " parameters, the model has " +
                    std::to_string(arena.params().size()));
  }
  for (size_t i = 0; i < p.params.size(); ++i) {
    const ParamInfo& a = arena.params()[i];
    const ParamInfo& b = p.params[i];
    if (a.name != b.name || a.shape != b.shape || a.offset != b.offset) {
      return mismatch("parameter " + std::to_string(i) + " is " + b.name + " " +
                      b.shape.ToString() + " at " + std::to_string(b.offset) + ", the model has " +
                      a.name + " " + a.shape.ToString() + " at " + std::to_string(a.offset));
    }
  }
  if (p.arena_size != arena.size()) {
    return mismatch("arena size " + std::to_string(p.arena_size) + ", the model has " +
                    std::to_string(arena.size()));
  }
  if (targets.optimizer && !p.has_adam) {
    return Status::FailedPrecondition("checkpoint " + path + " has no optimiser state (ADAM)");
  }
  if (targets.ema && !p.has_ema) {
    return Status::FailedPrecondition("checkpoint " + path + " has no parameter EMA (EMA_)");
  }
  // Every check passed: commit.
  std::copy(p.params_data.begin(), p.params_data.end(), arena.data());
  if (targets.optimizer) {
    targets.optimizer->RestoreState(std::move(p.adam_m), std::move(p.adam_v), p.adam_step,
                                    p.adam_skipped);
  }
  if (targets.ema) targets.ema->RestoreValues(std::move(p.ema_values));
  if (state) *state = std::move(p.state);
  return Status::Ok();
}

Expected<CheckpointInfo> InspectCheckpoint(const std::string& path) {
  WLA3_ASSIGN_OR_RETURN(Parsed p, ReadAndVerify(path));
  CheckpointInfo info;
  info.version = p.version;
  info.model_config = std::move(p.model_config);
  info.params = std::move(p.params);
  info.arena_size = p.arena_size;
  info.has_optimizer = p.has_adam;
  info.has_ema = p.has_ema;
  info.state = std::move(p.state);
  return info;
}

}  // namespace wla3::nn
