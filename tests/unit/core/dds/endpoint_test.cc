#include "wla3/dds/endpoint.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <set>
#include <thread>
#include <utility>
#include <vector>

#include "test_domain.h"
#include "wla3_idl/dds_test_types.h"
#include "wla3_idl/dds_test_typesPubSubTypes.h"

namespace wla3::dds {
namespace {

using EchoPS = wla3_test::EchoPubSubType;

std::unique_ptr<Participant> MakeParticipant(const char* name) {
  ParticipantOptions o;
  o.domain = testing::UniqueDomain();
  o.name = name;
  auto p = Participant::Create(o);
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return std::move(p).value();
}

wla3_test::Echo MakeEcho(const std::string& name, int value, std::string text = "") {
  wla3_test::Echo e;
  e.name(name);
  e.value(value);
  e.text(std::move(text));
  return e;
}

TEST(Endpoint, TransientLocalReaderJoiningLateGetsTheLastSamplePerKey) {
  auto a = MakeParticipant("writer");
  auto b = MakeParticipant("reader");
  TopicQos qos{.reliable = true, .transient_local = true, .history_depth = 1};
  auto writer = Writer<EchoPS>::Create(*a, "test/state", qos);
  ASSERT_TRUE(writer.ok());
  {
    Status st = (*writer)->Write(MakeEcho("job-1", 1));
    ASSERT_TRUE(st.ok()) << st.ToString();
  }
  ASSERT_TRUE((*writer)->Write(MakeEcho("job-1", 2)).ok());
  ASSERT_TRUE((*writer)->Write(MakeEcho("job-2", 7)).ok());

  auto reader = Reader<EchoPS>::Create(*b, "test/state", qos);
  ASSERT_TRUE(reader.ok());
  std::map<std::string, int> got;
  wla3_test::Echo e;
  SampleMeta meta;
  const Deadline deadline = Deadline::InMillis(5000);
  while (got.size() < 2 && (*reader)->TakeWait(&e, deadline, &meta)) got[e.name()] = e.value();
  EXPECT_EQ(got, (std::map<std::string, int>{{"job-1", 2}, {"job-2", 7}}));
  EXPECT_EQ(meta.writer_guid.size(), 32u);
}

// Fast DDS's default resource limits hold ten instances; the eleventh key's samples were
// dropped without an error on either side (a coordinator stopped hearing attempt reports
// after ten attempt-ranks). Topics hold as many keys as they are given.
TEST(Endpoint, AKeyedTopicDeliversEveryKeyNotJustTen) {
  auto a = MakeParticipant("writer");
  auto b = MakeParticipant("reader");
  TopicQos qos{.reliable = true, .transient_local = true, .history_depth = 1};
  auto writer = Writer<EchoPS>::Create(*a, "test/many-keys", qos);
  ASSERT_TRUE(writer.ok());
  constexpr int kKeys = 64;
  for (int k = 0; k < kKeys; ++k) {
    Status st = (*writer)->Write(MakeEcho("attempt-" + std::to_string(k), k));
    ASSERT_TRUE(st.ok()) << "key " << k << ": " << st.ToString();
  }
  auto reader = Reader<EchoPS>::Create(*b, "test/many-keys", qos);
  ASSERT_TRUE(reader.ok());
  std::set<std::string> got;
  wla3_test::Echo e;
  const Deadline deadline = Deadline::InMillis(10000);
  while (got.size() < kKeys && (*reader)->TakeWait(&e, deadline)) got.insert(e.name());
  EXPECT_EQ(got.size(), static_cast<size_t>(kKeys));
  // And a live reader keeps receiving new keys after the first ten.
  for (int k = kKeys; k < kKeys + 20; ++k)
    ASSERT_TRUE((*writer)->Write(MakeEcho("attempt-" + std::to_string(k), k)).ok());
  const Deadline later = Deadline::InMillis(10000);
  while (got.size() < kKeys + 20 && (*reader)->TakeWait(&e, later)) got.insert(e.name());
  EXPECT_EQ(got.size(), static_cast<size_t>(kKeys + 20));
}

TEST(Endpoint, CarriesAOneMebibyteString) {
  auto a = MakeParticipant("writer");
  auto b = MakeParticipant("reader");
  TopicQos qos{.reliable = true, .history_depth = 4};
  std::atomic<size_t> received_size{0};
  auto reader = Reader<EchoPS>::Create(
      *b, "test/big", qos,
      [&](const wla3_test::Echo& e, const SampleMeta&) { received_size = e.text().size(); });
  auto writer = Writer<EchoPS>::Create(*a, "test/big", qos);
  ASSERT_TRUE(reader.ok() && writer.ok());
  ASSERT_TRUE((*writer)->WaitForReaders(1, Deadline::InMillis(5000)));
  std::string big(1 << 20, 'x');
  ASSERT_TRUE((*writer)->Write(MakeEcho("big", 1, big)).ok());
  const Deadline deadline = Deadline::InMillis(5000);
  while (received_size.load() == 0 && !deadline.Expired())
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(received_size.load(), big.size());
}

// A reader with a sample bound refuses a longer sample from a writer that has none (a
// peer on the network), before reassembling it, and goes on with the next one.
TEST(Endpoint, AReaderRefusesASampleOverItsBoundAndTakesTheNext) {
  auto a = MakeParticipant("unbounded-writer");
  auto b = MakeParticipant("bounded-reader");
  std::mutex mu;
  std::vector<std::pair<std::string, size_t>> got;
  auto reader = Reader<EchoPS>::Create(
      *b, "test/bounded", {.reliable = true, .history_depth = 4, .max_sample_bytes = 64 << 10},
      [&](const wla3_test::Echo& e, const SampleMeta&) {
        std::lock_guard<std::mutex> lock(mu);
        got.emplace_back(e.name(), e.text().size());
      });
  auto writer = Writer<EchoPS>::Create(*a, "test/bounded", {.reliable = true, .history_depth = 4});
  ASSERT_TRUE(reader.ok() && writer.ok());
  ASSERT_TRUE((*writer)->WaitForReaders(1, Deadline::InMillis(5000)));
  ASSERT_TRUE((*writer)->Write(MakeEcho("small-1", 1, std::string(1000, 'x'))).ok());
  ASSERT_TRUE((*writer)->Write(MakeEcho("large", 2, std::string(1 << 20, 'x'))).ok());
  ASSERT_TRUE((*writer)->Write(MakeEcho("small-2", 3, std::string(1000, 'x'))).ok());
  const Deadline deadline = Deadline::InMillis(5000);
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mu);
      if (got.size() >= 2 || deadline.Expired()) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // anything late shows
  std::lock_guard<std::mutex> lock(mu);
  // Both small ones, in either order: under load the first was once delivered after the
  // second (repaired after the refused sample), so the order is not asserted.
  std::sort(got.begin(), got.end());
  EXPECT_EQ(got,
            (std::vector<std::pair<std::string, size_t>>{{"small-1", 1000}, {"small-2", 1000}}));
}

// Our own writer does not send what its readers would refuse, and says why.
TEST(Endpoint, AWriterRefusesASampleOverItsBoundNamingIt) {
  auto a = MakeParticipant("writer");
  auto writer =
      Writer<EchoPS>::Create(*a, "test/bounded-writer",
                             {.reliable = true, .history_depth = 4, .max_sample_bytes = 64 << 10});
  ASSERT_TRUE(writer.ok());
  EXPECT_TRUE((*writer)->Write(MakeEcho("fits", 1, std::string(60 << 10, 'x'))).ok());
  Status st = (*writer)->Write(MakeEcho("over", 2, std::string(65 << 10, 'x')));
  EXPECT_EQ(st.code(), Code::kInvalidArgument) << st.ToString();
  EXPECT_NE(st.message().find("topic 'test/bounded-writer'"), std::string::npos) << st.ToString();
  EXPECT_NE(st.message().find("bound of 65536 bytes"), std::string::npos) << st.ToString();
}

// The bound is the type's within a participant (one registration each): a second bound
// for the same type is refused when the endpoint is made, not discovered later.
TEST(Endpoint, OneTypeHasOneSampleBoundPerParticipant) {
  auto a = MakeParticipant("bounds");
  auto first = Reader<EchoPS>::Create(*a, "test/bound-a", {.max_sample_bytes = 64 << 10});
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  auto same = Writer<EchoPS>::Create(*a, "test/bound-b", {.max_sample_bytes = 64 << 10});
  EXPECT_TRUE(same.ok()) << same.status().ToString();
  auto other = Writer<EchoPS>::Create(*a, "test/bound-c", {.max_sample_bytes = 128 << 10});
  ASSERT_FALSE(other.ok());
  EXPECT_NE(other.status().message().find("one max_sample_bytes per type"), std::string::npos)
      << other.status().ToString();
  auto negative = Writer<EchoPS>::Create(*a, "test/bound-d", {.max_sample_bytes = -1});
  EXPECT_EQ(negative.status().code(), Code::kInvalidArgument);
}

// A process that leaves right after its last write waits for the acknowledgment: once it
// has it, the sample is the reader's even though the writer and its participant are gone.
TEST(Endpoint, AnAcknowledgedSampleOutlivesItsWriter) {
  auto b = MakeParticipant("reader");
  TopicQos qos{.reliable = true, .history_depth = 4};
  auto reader = Reader<EchoPS>::Create(*b, "test/acks", qos);
  ASSERT_TRUE(reader.ok());
  {
    auto a = MakeParticipant("writer");
    auto writer = Writer<EchoPS>::Create(*a, "test/acks", qos);
    ASSERT_TRUE(writer.ok());
    ASSERT_TRUE((*writer)->WaitForReaders(1, Deadline::InMillis(5000)));
    ASSERT_TRUE((*writer)->Write(MakeEcho("last", 7)).ok());
    EXPECT_TRUE((*writer)->WaitForAcknowledgments(Deadline::InMillis(5000)));
  }
  wla3_test::Echo e;
  ASSERT_TRUE((*reader)->TakeWait(&e, Deadline::InMillis(500)));
  EXPECT_EQ(e.value(), 7);
}

// A reader with no room left does not acknowledge, so the wait ends false at its deadline.
TEST(Endpoint, WaitForAcknowledgmentsIsFalseAtItsDeadlineWhileAReaderHasNoRoom) {
  auto a = MakeParticipant("writer");
  auto b = MakeParticipant("reader");
  TopicQos writer_qos{.reliable = true, .history_depth = 0};
  TopicQos reader_qos{.reliable = true, .history_depth = 0, .max_samples = 1, .max_instances = 1};
  auto reader = Reader<EchoPS>::Create(*b, "test/acks-full", reader_qos);
  auto writer = Writer<EchoPS>::Create(*a, "test/acks-full", writer_qos);
  ASSERT_TRUE(reader.ok() && writer.ok());
  ASSERT_TRUE((*writer)->WaitForReaders(1, Deadline::InMillis(5000)));
  for (int k = 0; k < 3; ++k) ASSERT_TRUE((*writer)->Write(MakeEcho("s", k)).ok());

  const auto t0 = SteadyClock::now();
  EXPECT_FALSE((*writer)->WaitForAcknowledgments(Deadline::InMillis(300)))
      << "a reader holding one sample cannot have acknowledged three";
  const auto waited = SteadyClock::now() - t0;
  EXPECT_GE(waited, std::chrono::milliseconds(250));
  EXPECT_LT(waited, std::chrono::milliseconds(3000)) << "the wait is bounded by its deadline";
}

TEST(Endpoint, WaitForAcknowledgmentsWithNoReaderSucceedsAtOnce) {
  auto a = MakeParticipant("writer");
  auto writer = Writer<EchoPS>::Create(*a, "test/acks-alone", TopicQos{.reliable = true});
  ASSERT_TRUE(writer.ok());
  ASSERT_TRUE((*writer)->Write(MakeEcho("s", 1)).ok());
  EXPECT_TRUE((*writer)->WaitForAcknowledgments(Deadline::InMillis(1000)));
}

TEST(Endpoint, DeletedWriterIsReportedLostToALivelinessReader) {
  auto a = MakeParticipant("writer");
  auto b = MakeParticipant("reader");
  TopicQos qos{.reliable = true, .history_depth = 1, .liveliness_lease_ms = 500};
  std::mutex mu;
  std::set<std::string> alive, lost;
  ReaderEvents events;
  events.on_writer_alive = [&](const std::string& g) {
    std::lock_guard<std::mutex> l(mu);
    alive.insert(g);
  };
  events.on_writer_lost = [&](const std::string& g) {
    std::lock_guard<std::mutex> l(mu);
    lost.insert(g);
  };
  std::string sample_writer;
  auto reader = Reader<EchoPS>::Create(
      *b, "test/live", qos,
      [&](const wla3_test::Echo&, const SampleMeta& m) {
        std::lock_guard<std::mutex> l(mu);
        sample_writer = m.writer_guid;
      },
      events);
  ASSERT_TRUE(reader.ok());
  {
    auto writer = Writer<EchoPS>::Create(*a, "test/live", qos);
    ASSERT_TRUE(writer.ok());
    ASSERT_TRUE((*writer)->WaitForReaders(1, Deadline::InMillis(5000)));
    ASSERT_TRUE((*writer)->Write(MakeEcho("w", 1)).ok());
    const Deadline d = Deadline::InMillis(5000);
    while (!d.Expired()) {
      {
        std::lock_guard<std::mutex> l(mu);
        if (!sample_writer.empty() && !alive.empty()) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  const Deadline d = Deadline::InMillis(5000);
  while (!d.Expired()) {
    {
      std::lock_guard<std::mutex> l(mu);
      if (!lost.empty()) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::lock_guard<std::mutex> l(mu);
  ASSERT_EQ(lost.size(), 1u);
  EXPECT_EQ(*lost.begin(), sample_writer) << "the lost writer is the one that wrote";
  EXPECT_EQ(alive.count(sample_writer), 1u);
}

}  // namespace
}  // namespace wla3::dds
