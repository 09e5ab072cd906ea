// ValidateEpisodeFile: the checks behind `wla3-g1sim inspect`.
#include <cmath>
#include <optional>
#include <set>
#include <sstream>

#include "wla3/data/episode.h"

namespace wla3::data {
namespace {

std::string ShapeString(const std::vector<size_t>& d) {
  std::string s = "(";
  for (size_t i = 0; i < d.size(); ++i) s += (i ? "," : "") + std::to_string(d[i]);
  return s + ")";
}

// The attributes, and the keys each family must and must not have (absent, never
// zero-filled), with their shapes.
void CheckAttributesAndKeys(const EpisodeReader& r, size_t T, std::vector<std::string>* problems) {
  const EpisodeAttributes& a = r.attributes();
  auto problem = [&](const std::string& m) { problems->push_back(m); };
  if (r.num_steps() <= 0) problem("attribute num_steps must be > 0");
  if (!(a.fps > 0 && a.fps <= 1000))
    problem("attribute fps out of range: " + std::to_string(a.fps));
  if (a.format_version < 1 || a.format_version > kFormatVersion)
    problem("format_version " + std::to_string(a.format_version) + " is not within 1.." +
            std::to_string(kFormatVersion));
  if (a.instruction.empty()) problem("attribute instruction is empty");
  static const std::set<std::string> kFamilies = {"g1", "human", "umi"};
  if (!kFamilies.count(a.family))
    problem("unknown family '" + a.family + "' (valid: g1, human, umi)");

  std::vector<std::pair<std::string, std::vector<size_t>>> required;  // key, trailing dims
  std::vector<std::string> forbidden;
  if (a.family == "g1") {
    required = {{kStateJointPosition, {14}},
                {kStateEffectorPosition, {2}},
                {kActionJointPosition, {14}},
                {kActionEffectorPosition, {2}}};
  } else if (a.family == "umi") {
    required = {
        {kStateEndPosition, {1, 3}}, {kStateEndOrientation, {1, 4}}, {kStateEffectorPosition, {1}}};
    forbidden = {kStateJointPosition, kActionJointPosition};
  } else if (a.family == "human") {
    forbidden = {kStateJointPosition,     kStateEffectorPosition, kActionJointPosition,
                 kActionEffectorPosition, kStateEndPosition,      kStateEndOrientation};
  }
  for (const auto& [key, tail] : required) {
    auto shape = r.Shape(key);
    if (!shape.ok()) {
      problem("family " + a.family + " requires " + key + " (missing)");
      continue;
    }
    std::vector<size_t> want = {T};
    want.insert(want.end(), tail.begin(), tail.end());
    if (*shape != want)
      problem(key + " has shape " + ShapeString(*shape) + ", expected " + ShapeString(want));
  }
  for (const auto& key : forbidden)
    if (r.Has(key)) problem("family " + a.family + " must not record " + key);
  if (r.Cameras().empty()) problem("no camera stream under observations/images");
}

// Reads dataset `key` whole (a truncated file or a corrupted chunk fails here), checks
// its rows and values, and returns its summary line; nullopt when it cannot be read.
std::optional<std::string> ReadAndSummarise(const EpisodeReader& r, const std::string& key,
                                            size_t T, std::vector<std::string>* problems) {
  auto problem = [&](const std::string& m) { problems->push_back(m); };
  auto shape = r.Shape(key);
  if (!shape.ok()) {
    problem(shape.status().message());
    return std::nullopt;
  }
  if (shape->empty() || (*shape)[0] != T) {
    problem(key + " has " +
            (shape->empty() ? std::string("no rows") : std::to_string((*shape)[0]) + " rows") +
            ", expected num_steps = " + std::to_string(T));
    return std::nullopt;
  }
  std::ostringstream line;
  line << key << " " << ShapeString(*shape);
  if (key.rfind(kImagesGroup, 0) == 0) {
    const std::string cam = key.substr(std::string(kImagesGroup).size() + 1);
    if (shape->size() != 4 || (*shape)[3] != 3)
      problem(key + " has shape " + ShapeString(*shape) + ", expected (T,H,W,3)");
    auto img = r.ReadImages(cam);
    if (!img.ok()) {
      problem(img.status().message());
      return std::nullopt;
    }
    double mean = 0;
    for (uint8_t v : img->data) mean += v;
    line << " uint8 mean " << (img->data.empty() ? 0 : mean / img->data.size());
  } else if (key.rfind(kDepthGroup, 0) == 0) {
    const std::string cam = key.substr(std::string(kDepthGroup).size() + 1);
    if (shape->size() != 3)
      problem(key + " has shape " + ShapeString(*shape) + ", expected (T,H,W)");
    auto d = r.ReadDepth(cam);
    if (!d.ok()) {
      problem(d.status().message());
      return std::nullopt;
    }
    uint16_t lo = 65535, hi = 0;
    for (uint16_t v : d->data)
      if (v) lo = std::min(lo, v), hi = std::max(hi, v);
    line << " mm " << lo << ".." << hi;
  } else if (key == kPrimitiveLabel) {
    std::vector<std::string> names;
    auto l = r.ReadPrimitives(&names);
    if (!l.ok()) {
      problem(l.status().message());
      return std::nullopt;
    }
    if (names.empty()) problem(std::string(kPrimitiveLabel) + " has no names attribute");
    for (uint8_t v : l->data)
      if (v >= names.size()) {
        problem(std::string(kPrimitiveLabel) + " value " + std::to_string(v) + " has no name (" +
                std::to_string(names.size()) + " names)");
        break;
      }
    line << " labels " << names.size();
  } else {
    auto f = r.ReadFloat(key);
    if (!f.ok()) {
      problem(f.status().message());
      return std::nullopt;
    }
    float lo = INFINITY, hi = -INFINITY;
    size_t bad = 0;
    for (float v : f->data) {
      if (!std::isfinite(v))
        ++bad;
      else
        lo = std::min(lo, v), hi = std::max(hi, v);
    }
    if (bad) problem(key + " has " + std::to_string(bad) + " non-finite values");
    line << " float " << lo << ".." << hi;
  }
  return line.str();
}

}  // namespace

ValidationReport ValidateEpisodeFile(const std::string& path) {
  ValidationReport rep;
  auto opened = EpisodeReader::Open(path);
  if (!opened.ok()) {
    rep.problems.push_back(opened.status().ToString());
    return rep;
  }
  const EpisodeReader& r = *opened;
  const size_t T = static_cast<size_t>(std::max(0, r.num_steps()));
  CheckAttributesAndKeys(r, T, &rep.problems);
  for (const auto& key : r.Keys())
    if (std::optional<std::string> line = ReadAndSummarise(r, key, T, &rep.problems))
      rep.summary.push_back(*line);
  return rep;
}

}  // namespace wla3::data
