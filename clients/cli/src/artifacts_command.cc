// `wla3 artifacts JOB`: a job's artifact files over the control plane (the `files` and
// `fetch` ops, jobs/artifact_transfer.h), so that a user on any host lists and downloads
// what a job wrote without the cluster's filesystem (docs/cli.md).
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "wla3/cli/cli.h"
#include "wla3/common/clock.h"
#include "wla3/jobs/artifact_transfer.h"

namespace wla3::cli {
namespace {

using json = nlohmann::json;

std::string Bytes(int64_t n) {
  char buf[32];
  if (n < 10 * 1024) {
    std::snprintf(buf, sizeof buf, "%lld B", static_cast<long long>(n));
  } else if (n < 10 * 1024 * 1024) {
    std::snprintf(buf, sizeof buf, "%.1f KiB", n / 1024.0);
  } else {
    std::snprintf(buf, sizeof buf, "%.1f MiB", n / 1048576.0);
  }
  return buf;
}

}  // namespace

int Cli::Artifacts(const std::string& job_id, const std::string& under, bool get,
                   const std::string& out_dir) {
  jobs::ControlRequestMsg req;
  req.op = jobs::kOpFiles;
  req.job_id = job_id;
  req.args_json = json{{"under", under}}.dump();
  jobs::ControlReplyMsg rep;
  int code = 0;
  if (!Request(req, &rep, &code)) return code;
  const json body = json::parse(rep.body_json, nullptr, false);
  if (body.is_discarded() || !body.contains("files") || !body["files"].is_array()) {
    err_ << "wla3: the coordinator's files reply is not the expected JSON\n";
    return kExitInternal;
  }
  const json& files = body["files"];
  if (!get) {
    if (options_.json) {
      out_ << body.dump(2) << "\n";
      return kExitOk;
    }
    std::vector<std::vector<std::string>> rows;
    for (const json& f : files)
      rows.push_back({f.value("path", ""), Bytes(f.value("size", int64_t{0}))});
    out_ << RenderTable({"path", "size"}, rows);
    if (body.value("truncated", false))
      out_ << "(more files than one reply lists: narrow it with --under)\n";
    return kExitOk;
  }

  if (files.empty()) {
    err_ << "wla3: " << job_id << " has no files under '" << under << "'\n";
    return kExitRefused;
  }
  // Each file to <out_dir>/<its path>, fetched in bounded chunks into a hidden file that
  // is renamed once whole, so an interrupted download never looks finished.
  namespace fs = std::filesystem;
  int64_t total = 0;
  json got = json::array();
  for (const json& f : files) {
    const std::string path = f.value("path", "");
    const fs::path target = fs::path(out_dir) / path;
    const fs::path partial = target.parent_path() / ("." + target.filename().string() + ".part");
    std::error_code ec;
    fs::create_directories(target.parent_path(), ec);
    if (ec) {
      err_ << "wla3: cannot create " << target.parent_path().string() << ": " << ec.message()
           << "\n";
      return kExitInternal;
    }
    std::ofstream file(partial, std::ios::binary | std::ios::trunc);
    if (!file) {
      err_ << "wla3: cannot write " << partial.string() << "\n";
      return kExitInternal;
    }
    int64_t offset = 0, size = -1;
    while (size < 0 || offset < size) {
      jobs::ControlRequestMsg fetch;
      fetch.op = jobs::kOpFetch;
      fetch.job_id = job_id;
      fetch.args_json =
          json{{"path", path}, {"offset", offset}, {"length", jobs::kFetchMaxBytes}}.dump();
      jobs::ControlReplyMsg chunk;
      if (!Request(fetch, &chunk, &code)) return code;
      const json c = json::parse(chunk.body_json, nullptr, false);
      if (c.is_discarded() || !c.contains("data") || !c["data"].is_string() ||
          c.value("offset", int64_t{-1}) != offset) {
        err_ << "wla3: the coordinator's fetch reply for " << path << " is not the expected JSON\n";
        return kExitInternal;
      }
      auto bytes = jobs::Base64Decode(c["data"].get<std::string>());
      if (!bytes.ok()) {
        err_ << "wla3: " << path << " at offset " << offset << ": " << bytes.status().message()
             << "\n";
        return kExitInternal;
      }
      const int64_t now_size = c.value("size", int64_t{-1});
      if (size >= 0 && now_size != size) {
        err_ << "wla3: " << path << " changed size while it was fetched (" << size << " -> "
             << now_size << " bytes); fetch it again once its stage has ended\n";
        return kExitRefused;
      }
      size = now_size;
      if (bytes->empty() && offset < size) {
        err_ << "wla3: " << path << ": the coordinator sent no bytes at offset " << offset << "\n";
        return kExitInternal;
      }
      file.write(bytes->data(), static_cast<std::streamsize>(bytes->size()));
      offset += static_cast<int64_t>(bytes->size());
      if (size == 0) break;
    }
    file.close();
    if (!file) {
      err_ << "wla3: writing " << partial.string() << " failed (disk full?)\n";
      return kExitInternal;
    }
    fs::rename(partial, target, ec);
    if (ec) {
      err_ << "wla3: cannot rename " << partial.string() << ": " << ec.message() << "\n";
      return kExitInternal;
    }
    total += size;
    got.push_back({{"path", path}, {"size", size}, {"file", target.string()}});
    if (!options_.json) out_ << target.string() << "  " << Bytes(size) << "\n";
  }
  if (options_.json) {
    out_ << json{{"files", got}, {"bytes", total}}.dump(2) << "\n";
  } else {
    out_ << got.size() << " files, " << Bytes(total) << "\n";
  }
  return kExitOk;
}

}  // namespace wla3::cli
