#include "wla3/jobs/path_rules.h"

#include <filesystem>
#include <sstream>
#include <system_error>

namespace wla3::jobs {
namespace {

namespace fs = std::filesystem;

// `p` with every symlink of its longest existing prefix resolved, `..` removed.
fs::path Resolved(const fs::path& p) {
  std::error_code ec;
  fs::path r = fs::weakly_canonical(p, ec);
  return ec ? p.lexically_normal() : r;
}

bool Inside(const fs::path& path, const fs::path& root) {
  auto r = root.begin(), p = path.begin();
  for (; r != root.end(); ++r, ++p) {
    if (r->empty()) continue;  // a trailing separator
    if (p == path.end() || *p != *r) return false;
  }
  return true;
}

std::string RootList(const PathRoots& roots) {
  if (roots.data_roots.empty())
    return "none given (--data-root DIR on the coordinator and workers)";
  std::string out;
  for (const auto& r : roots.data_roots) out += (out.empty() ? "" : ", ") + r;
  return out;
}

// A path option's items: its value split at commas, empty ones skipped.
std::vector<std::string> PathItems(const std::string& value) {
  std::vector<std::string> out;
  std::stringstream in(value);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

}  // namespace

Status CheckPathOption(const std::string& value, const PathRoots* roots) {
  for (const std::string& item : PathItems(value)) {
    const fs::path p(item);
    if (p.is_relative()) {
      // A stage folder is one level below the job's folder.
      const fs::path job = "/job";
      if (!Inside((job / "stage" / p).lexically_normal(), job))
        return Status::InvalidArgument("'" + item +
                                       "' leaves the job's artifact folder (rule: a relative path "
                                       "names the job's own artifacts)");
      continue;
    }
    if (roots == nullptr) continue;
    const fs::path target = Resolved(p);
    bool ok = false;
    for (const auto& root : roots->data_roots) ok = ok || Inside(target, Resolved(root));
    if (!ok)
      return Status::InvalidArgument(
          "'" + item + "'" + (target != p.lexically_normal() ? " (" + target.string() + ")" : "") +
          " is outside the data roots (rule: an absolute path lies inside a data root; roots: " +
          RootList(*roots) + ")");
  }
  return Status::Ok();
}

Status CheckResolvedPath(const std::string& resolved, const std::string& job_dir,
                         const PathRoots& roots) {
  const fs::path target = Resolved(resolved);
  if (Inside(target, Resolved(job_dir))) return Status::Ok();
  for (const auto& root : roots.data_roots)
    if (Inside(target, Resolved(root))) return Status::Ok();
  return Status::InvalidArgument("path " + resolved + " leads to " + target.string() +
                                 ", outside the job's folder " + job_dir + " and the data roots (" +
                                 RootList(roots) + ")");
}

}  // namespace wla3::jobs
