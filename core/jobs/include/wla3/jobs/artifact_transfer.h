// The `files` and `fetch` control ops: a job's artifacts for clients that do not share
// the cluster's filesystem (`wla3 artifacts`, the dashboard's videos). Paths are relative
// to the job's folder (<artifact_dir>/<job>/, e.g. "6-eval/report.md").
//
//   files  args {"under": "6-eval/videos" (optional)}
//          reply {"files": [{"path", "size", "mtime_ms"}], "truncated": bool}
//   fetch  args {"path", "offset" (default 0), "length" (default and at most kFetchMaxBytes)}
//          reply {"path", "size", "offset", "data": base64 of the bytes read}
//
// Header-only: the coordinator encodes, clients decode.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "wla3/common/status.h"

namespace wla3::jobs {

inline constexpr const char* kOpFiles = "files";
inline constexpr const char* kOpFetch = "fetch";
// Bytes per fetch: a reply stays well under the control plane's bounds.
inline constexpr int64_t kFetchMaxBytes = 256 << 10;
// Entries per files reply; more are cut and the reply says "truncated".
inline constexpr size_t kFilesMaxEntries = 20000;

// RFC 4648 base64 with padding.
inline std::string Base64Encode(std::string_view in) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v =
        uint32_t(uint8_t(in[i])) << 16 | uint32_t(uint8_t(in[i + 1])) << 8 | uint8_t(in[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out.push_back(kAlphabet[(v >> s) & 63]);
  }
  if (i < in.size()) {
    uint32_t v = uint32_t(uint8_t(in[i])) << 16;
    if (i + 1 < in.size()) v |= uint32_t(uint8_t(in[i + 1])) << 8;
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(i + 1 < in.size() ? kAlphabet[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

// Errors: Corruption naming the first offending offset (a length that is not a multiple
// of 4, a character outside the alphabet, misplaced padding).
inline Expected<std::string> Base64Decode(std::string_view in) {
  if (in.size() % 4 != 0)
    return Status::Corruption("base64: length " + std::to_string(in.size()) +
                              " is not a multiple of 4");
  std::array<int, 256> value{};
  value.fill(-1);
  const std::string_view alphabet =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  for (size_t k = 0; k < alphabet.size(); ++k) value[uint8_t(alphabet[k])] = int(k);
  std::string out;
  out.reserve(in.size() / 4 * 3);
  for (size_t i = 0; i < in.size(); i += 4) {
    const bool last = i + 4 == in.size();
    const int pad = last ? (in[i + 3] == '=') + (in[i + 2] == '=') : 0;
    if (pad == 1 && in[i + 2] == '=')
      return Status::Corruption("base64: misplaced padding at offset " + std::to_string(i + 2));
    uint32_t v = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = in[i + k];
      int d = 0;
      if (k >= 4 - pad) {
        if (c != '=')
          return Status::Corruption("base64: bad padding at offset " + std::to_string(i + k));
      } else if ((d = value[uint8_t(c)]) < 0) {
        return Status::Corruption("base64: character outside the alphabet at offset " +
                                  std::to_string(i + k));
      }
      v = v << 6 | uint32_t(d);
    }
    out.push_back(char(v >> 16));
    if (pad < 2) out.push_back(char(v >> 8 & 0xff));
    if (pad < 1) out.push_back(char(v & 0xff));
  }
  return out;
}

}  // namespace wla3::jobs
