// What the eval stage's rank 0 writes once every rank's episodes are in (private to
// core/stages): report.json, report.md, report.png, metrics.jsonl, the log's table, and
// the stage's result row. The summary itself (SummariseEval, EvalMarkdown,
// WriteEvalChart) is public in wla3/stages/eval_summary.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval_options.h"
#include "wla3/common/status.h"
#include "wla3/stages/eval_summary.h"
#include "wla3/stages/stage.h"

namespace wla3::stages {

// Every rank's episodes, as rank 0 gathered them.
struct GatheredEpisodes {
  std::vector<EvalEpisode> all;  // rank order, each rank's in its cell order
  // Chunks the policy services refused to publish (output checks), over every rank; -1
  // when a rank that ran episodes did not say.
  int64_t chunks_rejected = -1;
};

// Writes the report files into the artifact folder and logs the table. `checkpoint` is
// the one evaluated (the selected one after selection); `selection` is select.json's
// content, or null without selection. Returns the result row (rates in %, the report's
// path) that `wla3 watch` prints. The chart and the metric history are pictures of
// report.json: when they cannot be written the reason is logged and the report stands.
// Errors: IoError writing report.json or report.md.
Expected<nlohmann::json> WriteEvalReport(StageContext& ctx, const EvalOptions& o,
                                         const std::string& checkpoint,
                                         const GatheredEpisodes& gathered,
                                         nlohmann::json selection);

}  // namespace wla3::stages
