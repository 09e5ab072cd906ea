#include "wla3/data/annotation.h"

#include <cstdint>
#include <cstring>

#include <nlohmann/json.hpp>

#include "wla3/common/file.h"
#include "wla3/common/hash.h"

namespace wla3::data {

namespace {

constexpr char kMagic[8] = {'W', 'L', 'A', '3', 'A', 'N', 'N', 'O'};
constexpr uint32_t kAnnotationVersion = 1;
constexpr size_t kPrefix = sizeof(kMagic) + 8;  // magic, version, header length

template <typename T>
void Put(std::string* out, const T& v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

}  // namespace

Status WriteAnnotation(const std::string& path, const EpisodeAnnotation& a) {
  const size_t t = static_cast<size_t>(a.transitions);
  if (a.transitions < 0 || a.z_bar.size() != t * size_t(a.latent_dim) ||
      a.g.size() != t * size_t(a.feature_dim) || a.c_seg.size() != a.g.size())
    return Status::InvalidArgument("annotation " + path + ": array sizes do not match " +
                                   std::to_string(a.transitions) + " transitions");
  nlohmann::json h = {{"episode", a.episode},       {"transitions", a.transitions},
                      {"latent_dim", a.latent_dim}, {"feature_dim", a.feature_dim},
                      {"segment", a.segment},       {"model_config", a.model_config}};
  const std::string header = h.dump();
  std::string out(kMagic, sizeof(kMagic));
  Put(&out, kAnnotationVersion);
  Put(&out, static_cast<uint32_t>(header.size()));
  out += header;
  for (const auto* v : {&a.z_bar, &a.g, &a.c_seg})
    out.append(reinterpret_cast<const char*>(v->data()), v->size() * sizeof(float));
  Put(&out, Hash64(out.data(), out.size()));
  return WriteFileAtomic(path, out);
}

Expected<EpisodeAnnotation> ReadAnnotation(const std::string& path) {
  WLA3_ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
  auto corrupt = [&](const std::string& what) {
    return Status::Corruption("annotation " + path + ": " + what);
  };
  if (bytes.size() < kPrefix + 8 || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    return corrupt("not a WLAM annotation file");
  uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  if (Hash64(bytes.data(), bytes.size() - 8) != stored)
    return corrupt("checksum mismatch (truncated or corrupt)");
  uint32_t version = 0, header_len = 0;
  std::memcpy(&version, bytes.data() + 8, 4);
  std::memcpy(&header_len, bytes.data() + 12, 4);
  if (version != kAnnotationVersion) return corrupt("version " + std::to_string(version));
  if (size_t(header_len) > bytes.size() - kPrefix - 8) return corrupt("header past the end");
  nlohmann::json h = nlohmann::json::parse(bytes.substr(kPrefix, header_len), nullptr, false);
  if (!h.is_object()) return corrupt("header is not a JSON object");
  // Each field checked for its type first: json::value would throw on a mismatch.
  auto text = [&](const char* key, std::string* out) {
    auto it = h.find(key);
    if (it == h.end() || !it->is_string()) return false;
    *out = it->get<std::string>();
    return true;
  };
  auto count = [&](const char* key, int64_t low, int64_t high, int* out) {
    auto it = h.find(key);
    if (it == h.end() || !it->is_number_integer()) return false;
    const int64_t v = it->get<int64_t>();
    if (v < low || v > high) return false;
    *out = static_cast<int>(v);
    return true;
  };
  EpisodeAnnotation a;
  if (!text("episode", &a.episode) || !text("model_config", &a.model_config))
    return corrupt("header: episode and model_config must be strings");
  if (!count("transitions", 0, kMaxAnnotationTransitions, &a.transitions))
    return corrupt("header: transitions must be an integer in [0, " +
                   std::to_string(kMaxAnnotationTransitions) + "]");
  if (!count("latent_dim", 1, kMaxAnnotationDim, &a.latent_dim) ||
      !count("feature_dim", 1, kMaxAnnotationDim, &a.feature_dim))
    return corrupt("header: latent_dim and feature_dim must be integers in [1, " +
                   std::to_string(kMaxAnnotationDim) + "]");
  if (!count("segment", 1, kMaxAnnotationTransitions, &a.segment))
    return corrupt("header: segment must be a positive integer");
  // Within the bounds these products cannot overflow.
  const size_t nz = size_t(a.transitions) * size_t(a.latent_dim),
               ng = size_t(a.transitions) * size_t(a.feature_dim);
  if (kPrefix + size_t(header_len) + sizeof(float) * (nz + 2 * ng) + 8 != bytes.size())
    return corrupt("sizes do not match the header");
  const char* p = bytes.data() + kPrefix + header_len;
  a.z_bar.resize(nz), a.g.resize(ng), a.c_seg.resize(ng);
  std::memcpy(a.z_bar.data(), p, sizeof(float) * nz);
  std::memcpy(a.g.data(), p + sizeof(float) * nz, sizeof(float) * ng);
  std::memcpy(a.c_seg.data(), p + sizeof(float) * (nz + ng), sizeof(float) * ng);
  return a;
}

}  // namespace wla3::data
