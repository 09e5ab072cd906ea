#include <hdf5.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <mutex>

#include "wla3/data/episode.h"

namespace wla3::data {

// Where format_version 1 kept the body lift, (T,1) m.
static constexpr const char* kV1LiftPosition = "state/lift/position";

namespace {

// HDF5 prints its error stack to stderr by default; we report through Status instead.
void QuietHdf5() {
  static std::once_flag once;
  std::call_once(once, [] { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); });
}

// Closes an HDF5 handle on scope exit.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

Status WriteStringAttr(hid_t obj, const char* name, const std::string& value) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), value.empty() ? 1 : value.size());
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.ok() || H5Awrite(attr.get(), type.get(), value.empty() ? "" : value.data()) < 0)
    return Status::IoError(std::string("cannot write attribute ") + name);
  return Status::Ok();
}

template <typename T>
Status WriteScalarAttr(hid_t obj, const char* name, hid_t type, T value) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(obj, name, type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.ok() || H5Awrite(attr.get(), type, &value) < 0)
    return Status::IoError(std::string("cannot write attribute ") + name);
  return Status::Ok();
}

Expected<std::string> ReadStringAttr(hid_t obj, const char* name) {
  if (H5Aexists(obj, name) <= 0)
    return Status::NotFound(std::string("attribute '") + name + "' missing");
  Handle attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_STRING)
    return Status::Corruption(std::string("attribute '") + name + "' is not a string");
  if (H5Tis_variable_str(type.get()) > 0) {
    char* s = nullptr;
    Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mem.get(), H5T_VARIABLE);
    if (H5Aread(attr.get(), mem.get(), &s) < 0)
      return Status::Corruption(std::string("attribute '") + name + "' unreadable");
    std::string out = s ? s : "";
    H5free_memory(s);
    return out;
  }
  const size_t n = H5Tget_size(type.get());
  std::string out(n, '\0');
  if (H5Aread(attr.get(), type.get(), out.data()) < 0)
    return Status::Corruption(std::string("attribute '") + name + "' unreadable");
  out.resize(std::strlen(out.c_str()));
  return out;
}

template <typename T>
Expected<T> ReadScalarAttr(hid_t obj, const char* name, hid_t mem_type) {
  if (H5Aexists(obj, name) <= 0)
    return Status::NotFound(std::string("attribute '") + name + "' missing");
  Handle attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  T v{};
  if (H5Aread(attr.get(), mem_type, &v) < 0)
    return Status::Corruption(std::string("attribute '") + name + "' unreadable");
  return v;
}

// Creates the groups on the way to `key` ("a/b/c" creates a and a/b).
Status MakeParents(hid_t file, const std::string& key) {
  for (size_t pos = key.find('/'); pos != std::string::npos; pos = key.find('/', pos + 1)) {
    const std::string g = key.substr(0, pos);
    if (H5Lexists(file, g.c_str(), H5P_DEFAULT) > 0) continue;
    Handle grp(H5Gcreate2(file, g.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    if (!grp.ok()) return Status::IoError("cannot create group " + g);
  }
  return Status::Ok();
}

template <typename T>
Status WriteDataset(hid_t file, const std::string& key, const Array<T>& a, hid_t type,
                    bool chunk_frames, int deflate) {
  WLA3_RETURN_IF_ERROR(MakeParents(file, key));
  if (a.data.size() != a.size())
    return Status::InvalidArgument(key + ": data size " + std::to_string(a.data.size()) +
                                   " does not match its dims");
  std::vector<hsize_t> dims(a.dims.begin(), a.dims.end());
  Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  if (chunk_frames && !dims.empty() && dims[0] > 0) {
    std::vector<hsize_t> chunk = dims;
    chunk[0] = 1;  // one frame per chunk: random access to frames for training
    H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
    H5Pset_fletcher32(dcpl.get());
    if (deflate > 0) {
      H5Pset_shuffle(dcpl.get());
      H5Pset_deflate(dcpl.get(), static_cast<unsigned>(deflate));
    }
  }
  Handle ds(H5Dcreate2(file, key.c_str(), type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
            H5Dclose);
  if (!ds.ok()) return Status::IoError("cannot create dataset " + key);
  if (!a.data.empty() && H5Dwrite(ds.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, a.data.data()) < 0)
    return Status::IoError("cannot write dataset " + key);
  return Status::Ok();
}

template <typename T>
Expected<Array<T>> ReadDataset(hid_t file, const std::string& key, hid_t mem_type, int frame = -1) {
  if (H5Lexists(file, key.c_str(), H5P_DEFAULT) <= 0)
    return Status::NotFound("dataset '" + key + "' absent");
  Handle ds(H5Dopen2(file, key.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) return Status::Corruption("dataset '" + key + "' cannot be opened");
  Handle space(H5Dget_space(ds.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) return Status::Corruption("dataset '" + key + "' has no valid shape");
  std::vector<hsize_t> dims(rank);
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  Array<T> out;
  if (frame >= 0) {
    if (rank < 1 || static_cast<hsize_t>(frame) >= dims[0])
      return Status::OutOfRange("frame " + std::to_string(frame) + " outside " + key);
    std::vector<hsize_t> start(rank, 0), count = dims;
    start[0] = frame;
    count[0] = 1;
    H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
    Handle mem(H5Screate_simple(rank, count.data(), nullptr), H5Sclose);
    out.dims.assign(count.begin() + 1, count.end());
    out.data.resize(out.size());
    if (H5Dread(ds.get(), mem_type, mem.get(), space.get(), H5P_DEFAULT, out.data.data()) < 0)
      return Status::Corruption("dataset '" + key + "' frame " + std::to_string(frame) +
                                " unreadable (truncated or corrupted chunk)");
    return out;
  }
  out.dims.assign(dims.begin(), dims.end());
  out.data.resize(out.size());
  if (!out.data.empty() &&
      H5Dread(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data.data()) < 0)
    return Status::Corruption("dataset '" + key +
                              "' unreadable (truncated file or corrupted chunk)");
  return out;
}

herr_t CollectKeys(hid_t, const char* name, const H5O_info_t* info, void* op) {
  if (info->type == H5O_TYPE_DATASET) static_cast<std::vector<std::string>*>(op)->push_back(name);
  return 0;
}

}  // namespace

Status WriteOptions::Validate() const {
  if (deflate_level < 0 || deflate_level > 9)
    return Status::InvalidArgument("WriteOptions: deflate_level must be within 0..9");
  return Status::Ok();
}

Status WriteEpisode(const std::string& path, const Episode& ep, const WriteOptions& options) {
  QuietHdf5();
  WLA3_RETURN_IF_ERROR(options.Validate());
  if (ep.num_steps <= 0) return Status::InvalidArgument("episode has no steps");
  auto check_rows = [&](const std::string& key, const std::vector<size_t>& dims) -> Status {
    if (dims.empty() || dims[0] != static_cast<size_t>(ep.num_steps))
      return Status::InvalidArgument(
          key + ": first dimension must be num_steps = " + std::to_string(ep.num_steps));
    return Status::Ok();
  };
  for (const auto& [k, a] : ep.arrays) WLA3_RETURN_IF_ERROR(check_rows(k, a.dims));
  for (const auto& [k, a] : ep.images) WLA3_RETURN_IF_ERROR(check_rows("images/" + k, a.dims));
  for (const auto& [k, a] : ep.depth) WLA3_RETURN_IF_ERROR(check_rows("depth/" + k, a.dims));
  if (!ep.primitive.dims.empty())
    WLA3_RETURN_IF_ERROR(check_rows(kPrimitiveLabel, ep.primitive.dims));

  const std::string tmp = path + ".tmp";
  {
    Handle file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    if (!file.ok()) return Status::IoError("cannot create " + tmp);
    const hid_t f = file.get();
    const EpisodeAttributes& a = ep.attrs;
    WLA3_RETURN_IF_ERROR(WriteStringAttr(f, "embodiment", a.embodiment));
    WLA3_RETURN_IF_ERROR(WriteStringAttr(f, "family", a.family));
    WLA3_RETURN_IF_ERROR(WriteStringAttr(f, "instruction", a.instruction));
    WLA3_RETURN_IF_ERROR(WriteStringAttr(f, "task", a.task));
    WLA3_RETURN_IF_ERROR(WriteStringAttr(f, "setting", a.setting));
    WLA3_RETURN_IF_ERROR(WriteStringAttr(f, "arm", a.arm));
    WLA3_RETURN_IF_ERROR(WriteScalarAttr(f, "fps", H5T_NATIVE_DOUBLE, a.fps));
    WLA3_RETURN_IF_ERROR(WriteScalarAttr<int8_t>(f, "success", H5T_NATIVE_INT8, a.success ? 1 : 0));
    WLA3_RETURN_IF_ERROR(WriteScalarAttr<int8_t>(f, "partial", H5T_NATIVE_INT8, a.partial ? 1 : 0));
    if (a.takeover_step > 0)
      WLA3_RETURN_IF_ERROR(WriteScalarAttr(f, "takeover_step", H5T_NATIVE_INT64, a.takeover_step));
    WLA3_RETURN_IF_ERROR(WriteScalarAttr(f, "seed", H5T_NATIVE_INT64, a.seed));
    WLA3_RETURN_IF_ERROR(WriteScalarAttr<int32_t>(f, "num_steps", H5T_NATIVE_INT32, ep.num_steps));
    WLA3_RETURN_IF_ERROR(
        WriteScalarAttr<int32_t>(f, "format_version", H5T_NATIVE_INT32, kFormatVersion));
    for (const auto& [k, arr] : ep.arrays)
      WLA3_RETURN_IF_ERROR(WriteDataset(f, k, arr, H5T_NATIVE_FLOAT, false, 0));
    for (const auto& [k, arr] : ep.images)
      WLA3_RETURN_IF_ERROR(WriteDataset(f, std::string(kImagesGroup) + "/" + k, arr,
                                        H5T_NATIVE_UINT8, true, options.deflate_level));
    for (const auto& [k, arr] : ep.depth)
      WLA3_RETURN_IF_ERROR(WriteDataset(f, std::string(kDepthGroup) + "/" + k, arr,
                                        H5T_NATIVE_UINT16, true, options.deflate_level));
    if (!ep.primitive.dims.empty()) {
      WLA3_RETURN_IF_ERROR(
          WriteDataset(f, kPrimitiveLabel, ep.primitive, H5T_NATIVE_UINT8, false, 0));
      Handle ds(H5Dopen2(f, kPrimitiveLabel, H5P_DEFAULT), H5Dclose);
      std::string names;
      for (const auto& n : ep.primitive_names) names += (names.empty() ? "" : ",") + n;
      WLA3_RETURN_IF_ERROR(WriteStringAttr(ds.get(), "names", names));
    }
    if (H5Fflush(f, H5F_SCOPE_GLOBAL) < 0) return Status::IoError("cannot flush " + tmp);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return Status::IoError("cannot rename " + tmp + " to " + path + ": " + ec.message());
  return Status::Ok();
}

Expected<EpisodeReader> EpisodeReader::Open(const std::string& path) {
  QuietHdf5();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return Status::NotFound(path + ": no such file");
  if (H5Fis_hdf5(path.c_str()) <= 0)
    return Status::Corruption(path + ": not an HDF5 file (bad signature or truncated header)");
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0)
    return Status::Corruption(path +
                              ": HDF5 file cannot be opened (truncated or corrupted: "
                              "its end-of-file or superblock is inconsistent)");
  EpisodeReader r;
  r.file_ = f;
  r.path_ = path;
  auto str = [&](const char* name, std::string* out) -> Status {
    auto v = ReadStringAttr(f, name);
    if (!v.ok()) return v.status().WithContext(path);
    *out = *v;
    return Status::Ok();
  };
  WLA3_RETURN_IF_ERROR(str("embodiment", &r.attrs_.embodiment));
  WLA3_RETURN_IF_ERROR(str("family", &r.attrs_.family));
  WLA3_RETURN_IF_ERROR(str("instruction", &r.attrs_.instruction));
  WLA3_RETURN_IF_ERROR(str("task", &r.attrs_.task));
  WLA3_RETURN_IF_ERROR(str("setting", &r.attrs_.setting));
  if (H5Aexists(f, "arm") > 0) WLA3_RETURN_IF_ERROR(str("arm", &r.attrs_.arm));
  auto fps = ReadScalarAttr<double>(f, "fps", H5T_NATIVE_DOUBLE);
  if (!fps.ok()) return fps.status().WithContext(path);
  r.attrs_.fps = *fps;
  auto success = ReadScalarAttr<int8_t>(f, "success", H5T_NATIVE_INT8);
  if (!success.ok()) return success.status().WithContext(path);
  r.attrs_.success = *success != 0;
  if (H5Aexists(f, "partial") > 0) {
    auto partial = ReadScalarAttr<int8_t>(f, "partial", H5T_NATIVE_INT8);
    if (!partial.ok()) return partial.status().WithContext(path);
    r.attrs_.partial = *partial != 0;
  }
  if (H5Aexists(f, "takeover_step") > 0) {
    auto takeover = ReadScalarAttr<int64_t>(f, "takeover_step", H5T_NATIVE_INT64);
    if (!takeover.ok()) return takeover.status().WithContext(path);
    if (*takeover < 0)
      return Status::Corruption(path + ": attribute takeover_step is negative (" +
                                std::to_string(*takeover) + ")");
    r.attrs_.takeover_step = *takeover;
  }
  auto seed = ReadScalarAttr<int64_t>(f, "seed", H5T_NATIVE_INT64);
  if (!seed.ok()) return seed.status().WithContext(path);
  r.attrs_.seed = *seed;
  auto steps = ReadScalarAttr<int32_t>(f, "num_steps", H5T_NATIVE_INT32);
  if (!steps.ok()) return steps.status().WithContext(path);
  r.num_steps_ = *steps;
  auto version = ReadScalarAttr<int32_t>(f, "format_version", H5T_NATIVE_INT32);
  if (!version.ok()) return version.status().WithContext(path);
  r.attrs_.format_version = *version;
  if (*version < 1 || *version > kFormatVersion)
    return Status::Corruption(path + ": format_version " + std::to_string(*version) +
                              " is not one this build reads (1.." + std::to_string(kFormatVersion) +
                              ")");
  if (H5Ovisit(f, H5_INDEX_NAME, H5_ITER_NATIVE, CollectKeys, &r.keys_) < 0)
    return Status::Corruption(path + ": the group structure cannot be walked (corrupted)");
  if (*version == 1)
    for (std::string& k : r.keys_)
      if (k == kV1LiftPosition) k = kStateWaistPosition;
  return r;
}

EpisodeReader::EpisodeReader(EpisodeReader&& o) noexcept
    : file_(o.file_),
      path_(std::move(o.path_)),
      attrs_(std::move(o.attrs_)),
      num_steps_(o.num_steps_),
      keys_(std::move(o.keys_)) {
  o.file_ = -1;
}
EpisodeReader& EpisodeReader::operator=(EpisodeReader&& o) noexcept {
  if (this != &o) {
    if (file_ >= 0) H5Fclose(file_);
    file_ = o.file_;
    o.file_ = -1;
    path_ = std::move(o.path_);
    attrs_ = std::move(o.attrs_);
    num_steps_ = o.num_steps_;
    keys_ = std::move(o.keys_);
  }
  return *this;
}
EpisodeReader::~EpisodeReader() {
  if (file_ >= 0) H5Fclose(file_);
}

bool EpisodeReader::Has(const std::string& key) const {
  for (const auto& k : keys_)
    if (k == key) return true;
  return false;
}

static std::vector<std::string> Children(const std::vector<std::string>& keys,
                                         const std::string& group) {
  std::vector<std::string> out;
  const std::string prefix = group + "/";
  for (const auto& k : keys)
    if (k.rfind(prefix, 0) == 0 && k.find('/', prefix.size()) == std::string::npos)
      out.push_back(k.substr(prefix.size()));
  return out;
}
std::vector<std::string> EpisodeReader::Cameras() const { return Children(keys_, kImagesGroup); }
std::vector<std::string> EpisodeReader::DepthCameras() const {
  return Children(keys_, kDepthGroup);
}

// The dataset that holds `key` in this file: a version-1 file keeps the waist's lift
// under its old name.
static std::string StoredKey(int format_version, const std::string& key) {
  return format_version == 1 && key == kStateWaistPosition ? kV1LiftPosition : key;
}

Expected<std::vector<size_t>> EpisodeReader::Shape(const std::string& key) const {
  if (!Has(key)) return Status::NotFound(path_ + ": dataset '" + key + "' absent");
  const std::string stored = StoredKey(attrs_.format_version, key);
  Handle ds(H5Dopen2(file_, stored.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) return Status::Corruption(path_ + ": dataset '" + key + "' cannot be opened");
  Handle space(H5Dget_space(ds.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) return Status::Corruption(path_ + ": dataset '" + key + "' has no valid shape");
  std::vector<hsize_t> dims(rank);
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  std::vector<size_t> shape(dims.begin(), dims.end());
  if (stored != key && shape.size() == 2) shape[1] = 2;  // (T,1) lift -> (T,2) pitch, lift
  return shape;
}

Expected<Array<float>> EpisodeReader::ReadFloat(const std::string& key) const {
  const std::string stored = StoredKey(attrs_.format_version, key);
  auto r = ReadDataset<float>(file_, stored, H5T_NATIVE_FLOAT);
  if (!r.ok()) return r.status().WithContext(path_);
  if (stored != key) {
    // (T,1) lift -> (T,2) waist: this body has no waist pitch, so pitch is 0.
    if (r->dims.size() != 2 || r->dims[1] != 1)
      return Status::Corruption(path_ + ": " + stored + " is not (T,1)");
    Array<float> waist{{r->dims[0], 2}, std::vector<float>(r->dims[0] * 2, 0.0f)};
    for (size_t t = 0; t < r->dims[0]; ++t) waist.data[2 * t + 1] = r->data[t];
    return waist;
  }
  if (attrs_.format_version == 1 && key == kStateEndOrientation) {
    if (r->dims.empty() || r->dims.back() != 4)
      return Status::Corruption(path_ + ": " + key + " has no quaternion axis of 4");
    for (size_t i = 0; i + 4 <= r->data.size(); i += 4)
      std::rotate(r->data.begin() + i, r->data.begin() + i + 1, r->data.begin() + i + 4);
  }
  return r;
}
Expected<Array<uint8_t>> EpisodeReader::ReadImages(const std::string& camera) const {
  auto r = ReadDataset<uint8_t>(file_, std::string(kImagesGroup) + "/" + camera, H5T_NATIVE_UINT8);
  if (!r.ok()) return r.status().WithContext(path_);
  return r;
}
Expected<Array<uint8_t>> EpisodeReader::ReadImageFrame(const std::string& camera, int t) const {
  auto r =
      ReadDataset<uint8_t>(file_, std::string(kImagesGroup) + "/" + camera, H5T_NATIVE_UINT8, t);
  if (!r.ok()) return r.status().WithContext(path_);
  return r;
}
Expected<Array<uint16_t>> EpisodeReader::ReadDepth(const std::string& camera) const {
  auto r = ReadDataset<uint16_t>(file_, std::string(kDepthGroup) + "/" + camera, H5T_NATIVE_UINT16);
  if (!r.ok()) return r.status().WithContext(path_);
  return r;
}
Expected<Array<uint8_t>> EpisodeReader::ReadPrimitives(std::vector<std::string>* names) const {
  auto r = ReadDataset<uint8_t>(file_, kPrimitiveLabel, H5T_NATIVE_UINT8);
  if (!r.ok()) return r.status().WithContext(path_);
  if (names) {
    names->clear();
    Handle ds(H5Dopen2(file_, kPrimitiveLabel, H5P_DEFAULT), H5Dclose);
    auto s = ReadStringAttr(ds.get(), "names");
    if (!s.ok()) return s.status().WithContext(path_ + ": " + kPrimitiveLabel);
    size_t start = 0;
    while (start <= s->size()) {
      size_t end = s->find(',', start);
      if (end == std::string::npos) end = s->size();
      names->push_back(s->substr(start, end - start));
      start = end + 1;
    }
  }
  return r;
}

Expected<Episode> ReadEpisode(const std::string& path) {
  WLA3_ASSIGN_OR_RETURN(EpisodeReader r, EpisodeReader::Open(path));
  Episode ep;
  ep.attrs = r.attributes();
  ep.num_steps = r.num_steps();
  for (const auto& k : r.Keys()) {
    if (k.rfind(kImagesGroup, 0) == 0 || k.rfind(kDepthGroup, 0) == 0 || k == kPrimitiveLabel)
      continue;
    WLA3_ASSIGN_OR_RETURN(ep.arrays[k], r.ReadFloat(k));
  }
  for (const auto& c : r.Cameras()) {
    WLA3_ASSIGN_OR_RETURN(ep.images[c], r.ReadImages(c));
  }
  for (const auto& c : r.DepthCameras()) {
    WLA3_ASSIGN_OR_RETURN(ep.depth[c], r.ReadDepth(c));
  }
  if (r.Has(kPrimitiveLabel)) {
    WLA3_ASSIGN_OR_RETURN(ep.primitive, r.ReadPrimitives(&ep.primitive_names));
  }
  return ep;
}

}  // namespace wla3::data
