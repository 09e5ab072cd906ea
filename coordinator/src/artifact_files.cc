#include "wla3/coordinator/artifact_files.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>

namespace wla3::coordinator {
namespace {

namespace fs = std::filesystem;

// Checks the shape of a relative path (no I/O).
Status CheckRelative(const std::string& relative) {
  if (relative.size() > 4096)
    return Status::InvalidArgument("artifact path longer than 4096 bytes");
  if (!relative.empty() && relative.front() == '/')
    return Status::InvalidArgument("artifact path '" + relative +
                                   "' is absolute; give it relative to the job's folder");
  size_t start = 0;
  while (start <= relative.size() && !relative.empty()) {
    const size_t end = std::min(relative.find('/', start), relative.size());
    const std::string part = relative.substr(start, end - start);
    if (part.empty() || part == "." || part == "..")
      return Status::InvalidArgument("artifact path '" + relative +
                                     "' has an empty, '.' or '..' component");
    if (part.front() == '.')
      return Status::InvalidArgument("artifact path '" + relative +
                                     "' names a hidden file (one still being written)");
    if (part.find('\0') != std::string::npos)
      return Status::InvalidArgument("artifact path has a NUL byte");
    start = end + 1;
  }
  return Status::Ok();
}

// The canonical path of `job_dir`/`relative`, which must exist and lie inside the
// canonical job folder.
Expected<fs::path> Inside(const std::string& job_dir, const std::string& relative) {
  WLA3_RETURN_IF_ERROR(CheckRelative(relative));
  std::error_code ec;
  const fs::path root = fs::canonical(job_dir, ec);
  if (ec) return Status::NotFound("the job's artifact folder " + job_dir + " does not exist");
  const fs::path target = fs::canonical(root / relative, ec);
  if (ec) return Status::NotFound("no artifact '" + relative + "' in " + job_dir);
  const std::string r = root.string(), t = target.string();
  if (t != r && t.rfind(r + "/", 0) != 0)
    return Status::InvalidArgument("artifact '" + relative + "' leads outside the job's folder");
  return target;
}

int64_t MtimeMs(const fs::path& p) {
  std::error_code ec;
  const auto t = fs::last_write_time(p, ec);
  if (ec) return 0;
  const auto sys = std::chrono::time_point_cast<std::chrono::milliseconds>(
      t - fs::file_time_type::clock::now() + std::chrono::system_clock::now());
  return sys.time_since_epoch().count();
}

}  // namespace

Expected<ArtifactListing> ListArtifactFiles(const std::string& job_dir, const std::string& under,
                                            size_t limit) {
  WLA3_ASSIGN_OR_RETURN(const fs::path start, Inside(job_dir, under));
  std::error_code ec;
  const fs::path root = fs::canonical(job_dir, ec);
  ArtifactListing out;
  auto add = [&](const fs::path& p, const fs::directory_entry& e) {
    if (out.files.size() >= limit) {
      out.truncated = true;
      return;
    }
    out.files.push_back(
        {fs::relative(p, root).string(), static_cast<int64_t>(e.file_size(ec)), MtimeMs(p)});
  };
  const fs::directory_entry first(start, ec);
  if (first.is_regular_file(ec)) {
    add(start, first);
    return out;
  }
  // Links are not followed: what they lead to is not the job's to hand out.
  for (fs::recursive_directory_iterator
           it(start, fs::directory_options::skip_permission_denied, ec),
       end;
       !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (!name.empty() && name.front() == '.') {
      if (it->is_directory(ec)) it.disable_recursion_pending();
      continue;
    }
    if (it->is_symlink(ec) || !it->is_regular_file(ec)) continue;
    add(it->path(), *it);
    if (out.truncated) break;
  }
  std::sort(out.files.begin(), out.files.end(),
            [](const ArtifactFile& a, const ArtifactFile& b) { return a.path < b.path; });
  return out;
}

Expected<std::string> ResolveArtifactFile(const std::string& job_dir, const std::string& relative) {
  if (relative.empty()) return Status::InvalidArgument("no artifact path given");
  WLA3_ASSIGN_OR_RETURN(const fs::path p, Inside(job_dir, relative));
  std::error_code ec;
  if (!fs::is_regular_file(p, ec))
    return Status::NotFound("artifact '" + relative + "' is not a file");
  return p.string();
}

Expected<ArtifactChunk> ReadArtifactChunk(const std::string& job_dir, const std::string& relative,
                                          int64_t offset, int64_t length) {
  if (offset < 0 || length < 1)
    return Status::InvalidArgument("fetch: offset must be >= 0 and length >= 1");
  WLA3_ASSIGN_OR_RETURN(const std::string path, ResolveArtifactFile(job_dir, relative));
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::IoError("cannot open " + path);
  in.seekg(0, std::ios::end);
  ArtifactChunk c;
  c.size = static_cast<int64_t>(in.tellg());
  c.offset = offset;
  if (offset >= c.size) return c;
  c.bytes.resize(static_cast<size_t>(std::min(length, c.size - offset)));
  in.seekg(offset);
  in.read(c.bytes.data(), static_cast<std::streamsize>(c.bytes.size()));
  if (in.gcount() != static_cast<std::streamsize>(c.bytes.size()))
    return Status::IoError("short read of " + path);
  return c;
}

}  // namespace wla3::coordinator
