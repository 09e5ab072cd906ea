#include "wla3/coordinator/job_store.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>

#include "wla3/testing/support.h"

namespace wla3::coordinator {
namespace {

jobs::JobSpec Spec(const std::string& name, int stages = 1) {
  std::string yaml = "version: 1\nname: " + name + "\npipeline:\n";
  for (int i = 0; i < stages; ++i)
    yaml += "  - stage: doctor\n    name: s" + std::to_string(i) + "\n";
  auto s = jobs::ParseJobSpec(yaml, name + ".yaml");
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return *s;
}

TEST(JobStore, CreatesJobsWithStagesAndListsNewestFirst) {
  testing::TempDir dir;
  auto store = JobStore::Open(dir.File("jobs.db"));
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  auto a = (*store)->CreateJob(Spec("a", 2), "a.yaml", "yaml-a", "", 1000);
  auto b = (*store)->CreateJob(Spec("b"), "b.yaml", "yaml-b", "", 2000);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->id, "job-1");
  EXPECT_EQ(b->id, "job-2");
  EXPECT_EQ(a->state, kJobQueued);
  auto stages = (*store)->GetStages(a->id);
  ASSERT_TRUE(stages.ok());
  ASSERT_EQ(stages->size(), 2u);
  EXPECT_EQ((*stages)[1].name, "s1");
  EXPECT_EQ((*stages)[1].state, kStagePending);
  EXPECT_NE((*stages)[0].options_json.find("\"rounds\":3"), std::string::npos);
  auto list = (*store)->ListJobs(0, false);
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 2u);
  EXPECT_EQ((*list)[0].id, "job-2");
  EXPECT_EQ((*store)->GetJob("job-9").status().code(), Code::kNotFound);
  auto events = (*store)->EventsOf(a->id, 0, 0);
  ASSERT_TRUE(events.ok());
  ASSERT_EQ(events->size(), 1u);
  EXPECT_EQ((*events)[0].kind, "submitted");
}

TEST(JobStore, SubmitKeyMakesRetriesIdempotent) {
  testing::TempDir dir;
  auto store = JobStore::Open(dir.File("jobs.db"));
  ASSERT_TRUE(store.ok());
  auto a = (*store)->CreateJob(Spec("a"), "a.yaml", "y", "client/1", 1);
  auto again = (*store)->CreateJob(Spec("a"), "a.yaml", "y", "client/1", 2);
  ASSERT_TRUE(a.ok() && again.ok());
  EXPECT_EQ(a->id, again->id);
  EXPECT_EQ((*store)->ListJobs(0, false)->size(), 1u);
}

TEST(JobStore, FailedTransactionLeavesNoTrace) {
  testing::TempDir dir;
  auto store = JobStore::Open(dir.File("jobs.db"));
  ASSERT_TRUE(store.ok());
  auto job = (*store)->CreateJob(Spec("a"), "a.yaml", "y", "", 1);
  ASSERT_TRUE(job.ok());
  Status s = (*store)->Transaction([&]() -> Status {
    JobRecord j = *job;
    j.state = kJobFailed;
    WLA3_RETURN_IF_ERROR((*store)->UpdateJob(j));
    WLA3_RETURN_IF_ERROR((*store)->AddEvent(j.id, "x", "y", 2));
    return Status::Internal("abort");
  });
  EXPECT_EQ(s.code(), Code::kInternal);
  EXPECT_EQ((*store)->GetJob(job->id)->state, kJobQueued);
  EXPECT_EQ((*store)->EventsOf(job->id, 0, 0)->size(), 1u);
}

TEST(JobStore, AJobKeepsItsFirstEventAndTheNewestUpToTheBound) {
  testing::TempDir dir;
  auto store = JobStore::Open(dir.File("jobs.db"));
  ASSERT_TRUE(store.ok());
  (*store)->set_max_events_per_job(5);
  auto job = (*store)->CreateJob(Spec("a"), "a.yaml", "y", "", 1);  // event 1: submitted
  auto other = (*store)->CreateJob(Spec("b"), "b.yaml", "y", "", 1);
  ASSERT_TRUE(job.ok() && other.ok());
  for (int i = 1; i <= 20; ++i)
    ASSERT_TRUE((*store)->AddEvent(job->id, "retry", "attempt " + std::to_string(i), 1 + i).ok());
  auto events = (*store)->EventsOf(job->id, 0, 0);
  ASSERT_TRUE(events.ok());
  ASSERT_EQ(events->size(), 5u);
  EXPECT_EQ((*events)[0].kind, "submitted");
  for (int k = 1; k < 5; ++k) EXPECT_EQ((*events)[k].message, "attempt " + std::to_string(16 + k));
  // Another job's events are its own.
  EXPECT_EQ((*store)->EventsOf(other->id, 0, 0)->size(), 1u);
}

TEST(JobStore, AttemptsRanksArtifactsRoundTrip) {
  testing::TempDir dir;
  std::string path = dir.File("jobs.db");
  {
    auto store = JobStore::Open(path);
    ASSERT_TRUE(store.ok());
    auto job = (*store)->CreateJob(Spec("a"), "a.yaml", "y", "", 1);
    AttemptRecord a;
    a.id = job->id + ".s0.a1";
    a.job_id = job->id;
    a.number = 1;
    a.generation = 1;
    a.started_ms = 5;
    for (int r = 0; r < 2; ++r) {
      RankRecord rk;
      rk.attempt_id = a.id;
      rk.rank = r;
      rk.worker_id = "w" + std::to_string(r + 1);
      a.ranks.push_back(rk);
    }
    ASSERT_TRUE((*store)->InsertAttempt(a).ok());
    EXPECT_EQ((*store)->InsertAttempt(a).code(), Code::kAlreadyExists);
    a.ranks[1].state = "succeeded";
    a.ranks[1].result_json = "{\"x\":1}";
    ASSERT_TRUE((*store)->UpdateAttempt(a).ok());
    ArtifactRecord art;
    art.job_id = job->id;
    art.attempt_id = a.id;
    art.kind = "checkpoint";
    art.path = "/tmp/ck";
    art.sha256 = "abc";
    art.size = 12;
    art.producer = "w1";
    ASSERT_TRUE((*store)->AddArtifact(art).ok());
    ASSERT_TRUE((*store)->AddArtifact(art).ok());  // same path: replaced, not doubled
  }
  auto store = JobStore::Open(path);
  ASSERT_TRUE(store.ok());
  auto running = (*store)->RunningAttempts();
  ASSERT_TRUE(running.ok());
  ASSERT_EQ(running->size(), 1u);
  ASSERT_EQ((*running)[0].ranks.size(), 2u);
  EXPECT_EQ((*running)[0].ranks[1].worker_id, "w2");
  EXPECT_EQ((*running)[0].ranks[1].result_json, "{\"x\":1}");
  EXPECT_EQ((*store)->ArtifactsOf("job-1")->size(), 1u);
}

// A process killed with SIGKILL right after a submit returned loses nothing.
// A long stage's history stays within its bound and spread over the whole run: one row
// every step for 20 000 steps into a 100-row budget keeps the first step, the final one
// (kept whatever its spacing) and rows whose gaps differ at most 4-fold.
TEST(JobStore, MetricHistoryIsBoundedAndEvenOverTheWholeStage) {
  testing::TempDir dir;
  auto store = JobStore::Open(dir.File("jobs.db"));
  ASSERT_TRUE(store.ok());
  auto job = (*store)->CreateJob(Spec("m", 2), "m.yaml", "y", "", 1);
  ASSERT_TRUE(job.ok());
  int stored = 0;
  for (int64_t step = 1; step <= 20000; ++step) {
    MetricRow row{1, step, 1000 + step, "{\"loss\":" + std::to_string(1.0 / double(step)) + "}"};
    auto added = (*store)->AddMetricRow(job->id, row, 100, /*keep=*/false);
    ASSERT_TRUE(added.ok()) << added.status().ToString();
    stored += *added ? 1 : 0;
  }
  ASSERT_TRUE((*store)->AddMetricRow(job->id, {1, 20001, 99, "{\"loss\":0}"}, 100, true).ok());
  // A repeated step (a resumed attempt) replaces its row.
  ASSERT_TRUE((*store)->AddMetricRow(job->id, {1, 1, 5, "{\"loss\":7}"}, 100, true).ok());
  ASSERT_TRUE((*store)->AddMetricRow(job->id, {0, 3, 7, "{\"a\":1}"}, 100, false).ok());
  auto all = (*store)->MetricsOf(job->id, -1);
  auto one = (*store)->MetricsOf(job->id, 1);
  ASSERT_TRUE(all.ok() && one.ok());
  EXPECT_EQ(all->size(), one->size() + 1);
  EXPECT_EQ(all->front().stage_index, 0);  // by stage, then step
  const std::vector<MetricRow>& h = *one;
  EXPECT_LE(h.size(), 100u);
  EXPECT_GE(h.size(), 50u);
  EXPECT_LT(stored, 20000);  // most rows were refused at once, not written then thinned
  EXPECT_EQ(h.front().step, 1);
  EXPECT_EQ(h.front().metrics_json, "{\"loss\":7}");
  EXPECT_EQ(h.back().step, 20001);
  int64_t lo = INT64_MAX, hi = 0;
  for (size_t i = 1; i + 1 < h.size(); ++i) {
    ASSERT_GT(h[i].step, h[i - 1].step);
    lo = std::min(lo, h[i].step - h[i - 1].step);
    hi = std::max(hi, h[i].step - h[i - 1].step);
  }
  EXPECT_LE(hi, 4 * lo) << "gaps from " << lo << " to " << hi;
}

TEST(JobStore, CommittedJobsSurviveKill9) {
  testing::TempDir dir;
  std::string path = dir.File("jobs.db");
  pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    auto store = JobStore::Open(path);
    if (!store.ok()) _exit(3);
    for (int i = 0; i < 5; ++i)
      if (!(*store)->CreateJob(Spec("k" + std::to_string(i)), "k.yaml", "y", "", i).ok()) _exit(4);
    raise(SIGKILL);  // no close, no destructor: as kill -9
    _exit(5);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << WEXITSTATUS(status);
  auto store = JobStore::Open(path);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  auto jobs = (*store)->ListJobs(0, false);
  ASSERT_TRUE(jobs.ok());
  EXPECT_EQ(jobs->size(), 5u);
}

TEST(JobStore, RefusesAFileThatIsNotAStore) {
  testing::TempDir dir;
  std::string path = dir.File("not.db");
  FILE* f = fopen(path.c_str(), "w");
  fputs("this is not sqlite at all, just text that is long enough to be a header", f);
  fclose(f);
  auto store = JobStore::Open(path);
  ASSERT_FALSE(store.ok());
}

}  // namespace
}  // namespace wla3::coordinator
