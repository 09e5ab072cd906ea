// The coordinator's database on a disk that fills up while a job runs: a real SQLite
// file on a real 1 MiB tmpfs, mounted in this test process's own mount namespace
// (skipped, with the reason, where mounting is not permitted). Artifacts live on the
// normal disk, so only the store's writes fail.
//
// What it holds the scheduler to: an attempt whose end cannot be written stays running
// in memory as it is in the store (it is not forgotten, so the job does not hang), the
// error names the database file, and the end is recorded as soon as space returns.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "wla3/nn/checkpoint.h"
#include "wla3/nn/parameter_arena.h"
#include "wla3/testing/gate_stage.h"
#include "wla3/testing/history_checker.h"
#include "wla3/testing/in_process_cluster.h"
#include "wla3/testing/support.h"

namespace wla3::testing {
namespace {

using nlohmann::json;

// A small tmpfs at `dir` in a mount namespace of this process's own (so nothing outside
// sees it), unmounted on destruction.
class SmallDisk {
 public:
  explicit SmallDisk(const std::string& dir) : dir_(dir) {
    std::filesystem::create_directories(dir);
    if (unshare(CLONE_NEWNS) != 0) {
      why_ = std::string("unshare(CLONE_NEWNS): ") + std::strerror(errno);
      return;
    }
    if (mount("none", "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
      why_ = std::string("making / private: ") + std::strerror(errno);
      return;
    }
    if (mount("wla3-full-disk", dir.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, "size=1m") != 0) {
      why_ = "mounting a tmpfs on " + dir + ": " + std::strerror(errno);
      return;
    }
    mounted_ = true;
  }
  ~SmallDisk() {
    if (mounted_) umount2(dir_.c_str(), MNT_DETACH);
  }
  bool mounted() const { return mounted_; }
  const std::string& why() const { return why_; }

  // Writes a file until the disk refuses; true when it did (ENOSPC).
  bool Fill() {
    int fd = open(Filler().c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd < 0) return false;
    std::vector<char> block(4096, 'x');
    int err = 0;
    while (true) {
      ssize_t n = write(fd, block.data(), block.size());
      if (n < 0) {
        err = errno;
        break;
      }
    }
    close(fd);
    return err == ENOSPC;
  }
  void Free() { std::filesystem::remove(Filler()); }

 private:
  std::string Filler() const { return dir_ + "/filler"; }
  std::string dir_;
  std::string why_;
  bool mounted_ = false;
};

std::string GateSpec(int attempts) {
  return "version: 1\nname: gate\npipeline:\n  - stage: doctor\n    world_size: {min: 1, max: 1}\n"
         "    max_attempts: " +
         std::to_string(attempts) + "\n";
}

json StatusBody(InProcessCluster& c, const std::string& job) {
  auto r = c.Call("status", job);
  EXPECT_TRUE(r.ok());
  return r.ok() ? json::parse(r->body_json) : json::object();
}

class FullDiskTest : public ::testing::Test {
 protected:
  void SetUp() override {
    gate_ = std::make_shared<GateState>();
    RegisterGateStage(registry_, "doctor", gate_);
    disk_ = std::make_unique<SmallDisk>(dir_.File("disk"));
    if (!disk_->mounted()) GTEST_SKIP() << "needs a private tmpfs: " << disk_->why();
    cluster_ = std::make_unique<InProcessCluster>(
        InProcessCluster::Options{.db_path = dir_.File("disk") + "/jobs.db",
                                  .artifact_dir = dir_.File("artifacts"),
                                  .adopt_grace_ms = 400,
                                  .registry = &registry_});
    ASSERT_TRUE(cluster_->StartCoordinator().ok());
    ASSERT_TRUE(cluster_->AddWorker("w1").ok());
    ASSERT_TRUE(cluster_->WaitForIdleWorkers(1, Deadline::InMillis(5000)));
  }
  void TearDown() override {
    cluster_.reset();  // before the disk goes
    disk_.reset();
  }

  // Submits a gate job and waits until its rank 0 checkpoint is in the store.
  std::string StartGateJob(int attempts) {
    auto job = cluster_->Submit(GateSpec(attempts));
    EXPECT_TRUE(job.ok()) << job.status().ToString();
    if (!job.ok()) return "";
    Deadline d = Deadline::InMillis(5000);
    while (StatusBody(*cluster_, *job)["stages"][0]["checkpoint"]["step"] != 3 && !d.Expired())
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    EXPECT_EQ(StatusBody(*cluster_, *job)["stages"][0]["checkpoint"]["step"], 3);
    return *job;
  }

  // The store's history holds every guarantee (history_checker.h).
  void ExpectAGoodHistory(const std::string& job) {
    auto history = ReadHistory(*cluster_->store());
    ASSERT_TRUE(history.ok()) << history.status().ToString();
    for (const auto& broken :
         CheckHistory(*history, {.accepted_jobs = {job}, .job_bound_ms = 30000}))
      ADD_FAILURE() << broken;
  }

  // Fills the disk, then writes events until SQLite itself reports the disk full (the
  // WAL may have room left in its last page). Returns the error.
  Status FillUntilTheStoreRefuses(const std::string& job) {
    EXPECT_TRUE(disk_->Fill());
    for (int i = 0; i < 1000; ++i) {
      Status s = cluster_->store()->AddEvent(job, "log", std::string(2048, 'f'), i);
      if (!s.ok()) return s;
    }
    return Status::Ok();
  }

  TempDir dir_;
  std::shared_ptr<GateState> gate_;
  stages::StageRegistry registry_;
  std::unique_ptr<SmallDisk> disk_;
  std::unique_ptr<InProcessCluster> cluster_;
};

TEST_F(FullDiskTest, ASucceededAttemptIsRecordedOnceSpaceReturns) {
  const std::string job = StartGateJob(1);
  ASSERT_FALSE(job.empty());
  Status full = FillUntilTheStoreRefuses(job);
  ASSERT_FALSE(full.ok()) << "the store kept accepting writes on a full disk";
  EXPECT_NE(full.message().find(dir_.File("disk") + "/jobs.db"), std::string::npos)
      << full.ToString();
  gate_->Release();  // the rank succeeds; recording that needs the disk
  std::this_thread::sleep_for(std::chrono::milliseconds(600));  // ~30 ticks of retries
  json body = StatusBody(*cluster_, job);
  EXPECT_EQ(body["state"], "running");
  EXPECT_EQ(body["stages"][0]["state"], "running");
  disk_->Free();
  ASSERT_TRUE(cluster_->WaitForJobState(job, "succeeded", Deadline::InMillis(5000)))
      << StatusBody(*cluster_, job).dump();
  body = StatusBody(*cluster_, job);
  ASSERT_EQ(body["attempts"].size(), 1u);
  EXPECT_EQ(body["attempts"][0]["state"], "succeeded");
  ExpectAGoodHistory(job);
}

TEST_F(FullDiskTest, AFailedAttemptIsRecordedAndRescheduledOnceSpaceReturns) {
  const std::string job = StartGateJob(2);
  ASSERT_FALSE(job.empty());
  ASSERT_FALSE(FillUntilTheStoreRefuses(job).ok());
  gate_->fail = true;  // the rank fails; recording that needs the disk
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  EXPECT_EQ(StatusBody(*cluster_, job)["stages"][0]["state"], "running");
  EXPECT_EQ(gate_->started.load(), 1);  // nothing rescheduled behind the store's back
  gate_->fail = false;
  gate_->Release();
  disk_->Free();
  ASSERT_TRUE(cluster_->WaitForJobState(job, "succeeded", Deadline::InMillis(5000)))
      << StatusBody(*cluster_, job).dump();
  json body = StatusBody(*cluster_, job);
  ASSERT_EQ(body["attempts"].size(), 2u);
  EXPECT_EQ(body["attempts"][0]["state"], "failed");
  EXPECT_NE(body["attempts"][0]["message"].get<std::string>().find("gate told to fail"),
            std::string::npos);
  EXPECT_EQ(body["attempts"][1]["state"], "succeeded");
  ASSERT_EQ(gate_->Seen().size(), 2u);
  EXPECT_EQ(gate_->Seen()[1].resume_step, 3);  // from the checkpoint the store kept
  ExpectAGoodHistory(job);
}

// A checkpoint written to a full artifact disk (a stage's folder on the same 1 MiB
// tmpfs): the write fails naming the checkpoint, leaves no partial file, and the last
// good checkpoint stays whole and loadable, which is the one the next attempt resumes
// from; once space returns, the same write succeeds.
TEST(ArtifactDiskFull, ACheckpointThatCannotBeWrittenLeavesTheLastOneWhole) {
  TempDir dir;
  SmallDisk disk(dir.File("disk"));
  if (!disk.mounted()) GTEST_SKIP() << "needs a private tmpfs: " << disk.why();
  nn::ParameterArena arena(1);
  arena.Add("w", {256, 256}, nn::Init::Uniform(-1, 1));  // 256 KiB of parameters
  (void)arena.View(0);
  const std::string folder = dir.File("disk") + "/job-1/2-wlam";
  std::filesystem::create_directories(folder);
  const std::string path = folder + "/wlam.ckpt";
  nn::TrainingState first;
  first.step = 100;
  ASSERT_TRUE(nn::SaveCheckpoint(path, "model", arena, first).ok());
  ASSERT_TRUE(disk.Fill());
  nn::TrainingState second;
  second.step = 200;
  const Status full = nn::SaveCheckpoint(path, "model", arena, second);
  ASSERT_FALSE(full.ok()) << "a checkpoint was written to a full disk";
  EXPECT_EQ(full.code(), Code::kIoError) << full.ToString();
  EXPECT_NE(full.message().find(path), std::string::npos) << full.ToString();
  for (const auto& e : std::filesystem::directory_iterator(folder))
    EXPECT_EQ(e.path().filename().string(), "wlam.ckpt") << "left behind: " << e.path();
  auto kept = nn::InspectCheckpoint(path);
  ASSERT_TRUE(kept.ok()) << kept.status().ToString();
  EXPECT_EQ(kept->state.step, 100);
  nn::ParameterArena loaded(1);
  loaded.Add("w", {256, 256}, nn::Init::Zeros());
  (void)loaded.View(0);
  nn::TrainingState state;
  ASSERT_TRUE(nn::LoadCheckpoint(path, "model", loaded, &state).ok());
  EXPECT_EQ(state.step, 100);
  EXPECT_EQ(std::memcmp(loaded.data(), arena.data(), arena.size() * sizeof(float)), 0);

  disk.Free();
  ASSERT_TRUE(nn::SaveCheckpoint(path, "model", arena, second).ok());
  kept = nn::InspectCheckpoint(path);
  ASSERT_TRUE(kept.ok()) << kept.status().ToString();
  EXPECT_EQ(kept->state.step, 200);
}

}  // namespace
}  // namespace wla3::testing
