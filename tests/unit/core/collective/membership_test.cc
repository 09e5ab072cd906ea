#include "wla3/collective/membership.h"

#include <gtest/gtest.h>

#include <thread>

#include "test_util.h"

namespace wla3::collective {
namespace {

constexpr MembershipOptions kFast{
    .min_world = 1, .initial_world = 3, .lease_ms = 300, .heartbeat_ms = 30};

struct Member {
  std::unique_ptr<Transport> transport;
  std::unique_ptr<Membership> membership;
  Expected<Generation> generation = Status::Internal("not formed");
};

std::vector<Member> Start(InprocHub& hub, int n, MembershipOptions options) {
  std::vector<Member> members(n);
  for (int m = 0; m < n; ++m) {
    members[m].transport = hub.Join(testing::kJob, static_cast<uint16_t>(m));
    members[m].membership = std::make_unique<Membership>(members[m].transport.get(), options);
  }
  return members;
}

void FormAll(std::vector<Member>& members, const std::vector<int>& which, uint32_t last,
             int64_t timeout_ms) {
  std::vector<std::thread> threads;
  for (int m : which) {
    threads.emplace_back([&, m] {
      members[m].generation = members[m].membership->Form(last, Deadline::InMillis(timeout_ms));
      if (members[m].generation.ok()) members[m].membership->SetActive(*members[m].generation);
    });
  }
  for (auto& t : threads) t.join();
}

// The root rule both ways of forming use. The member that finds a generation already
// started by another sees every presence but its own; before, that way left its own
// step out, so on a tie for the highest step, where the proposers named it root (the
// lowest id), it named the next member instead: the generation then disagreed on whose
// state every member adopts.
TEST(MakeGeneration, EveryMemberOfTheViewPicksTheSameRootItselfIncluded) {
  const uint64_t view = 0b1011;  // members 0, 1, 3
  auto presence = [](uint16_t m, uint64_t step) {
    Presence p;
    p.member = m;
    p.committed_step = step;
    return p;
  };
  const std::vector<Presence> all = {presence(0, 40), presence(1, 40), presence(3, 40)};
  for (uint16_t self : {0, 1, 3}) {
    std::vector<Presence> seen;
    for (const Presence& p : all)
      if (p.member != self) seen.push_back(p);
    const Generation g = MakeGeneration(7, view, seen, self, 40);
    EXPECT_EQ(g.id, 7u);
    EXPECT_EQ(g.members, (std::vector<uint16_t>{0, 1, 3}));
    EXPECT_EQ(g.root, 0) << "member " << self << " picked another root on a tie";
    EXPECT_EQ(g.root_step, 40u);
  }
  // The highest step wins whoever holds it, the member itself included; a member of the
  // view that is not seen counts as step 0, and presences outside the view never count.
  const std::vector<Presence> seen = {presence(0, 10), presence(2, 99), presence(3, 12)};
  EXPECT_EQ(MakeGeneration(8, view, seen, 1, 30).root, 1);
  EXPECT_EQ(MakeGeneration(8, view, seen, 1, 5).root, 3);
  EXPECT_EQ(MakeGeneration(8, view, {}, 3, 0).root, 0);
}

TEST(Membership, FirstGenerationWaitsForTheInitialWorld) {
  InprocHub hub;
  auto members = Start(hub, 3, kFast);
  FormAll(members, {0, 1, 2}, 0, 5000);
  for (auto& m : members) {
    ASSERT_TRUE(m.generation.ok()) << m.generation.status().ToString();
    EXPECT_EQ(1u, m.generation->id);
    EXPECT_EQ((std::vector<uint16_t>{0, 1, 2}), m.generation->members);
    EXPECT_EQ(members[0].generation->root, m.generation->root);
  }
}

TEST(Membership, LostMemberIsNamedAndSurvivorsFormTheNextGeneration) {
  InprocHub hub;
  auto members = Start(hub, 3, kFast);
  FormAll(members, {0, 1, 2}, 0, 5000);
  ASSERT_TRUE(members[0].generation.ok());
  const uint64_t view = members[0].generation->view;
  members[0].membership->SetCommittedStep(4);
  members[1].membership->SetCommittedStep(5);
  EXPECT_TRUE(members[0].membership->CheckView(view).ok());
  hub.Kill(2);
  const int64_t t0 = MonotonicNanos();
  Status lost;
  while ((lost = members[0].membership->CheckView(view)).ok()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const int64_t detect_ms = (MonotonicNanos() - t0) / 1000000;
  EXPECT_EQ(Code::kUnavailable, lost.code());
  EXPECT_NE(std::string::npos, lost.message().find("members [2] lost")) << lost.message();
  EXPECT_LT(detect_ms, 300 + 200);  // within the lease (plus a heartbeat)
  FormAll(members, {0, 1}, 1, 5000);
  for (int m : {0, 1}) {
    ASSERT_TRUE(members[m].generation.ok()) << members[m].generation.status().ToString();
    EXPECT_EQ(2u, members[m].generation->id);
    EXPECT_EQ((std::vector<uint16_t>{0, 1}), members[m].generation->members);
    EXPECT_EQ(1, members[m].generation->root);  // highest committed step
    EXPECT_EQ(5u, members[m].generation->root_step);
  }
}

TEST(Membership, BelowMinWorldFailsWithAClearReasonAfterABoundedWait) {
  InprocHub hub;
  MembershipOptions options = kFast;
  options.min_world = 3;
  auto members = Start(hub, 3, options);
  FormAll(members, {0, 1, 2}, 0, 5000);
  ASSERT_TRUE(members[0].generation.ok());
  hub.Kill(1);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  const int64_t t0 = MonotonicNanos();
  FormAll(members, {0, 2}, 1, 800);
  const int64_t waited = (MonotonicNanos() - t0) / 1000000;
  for (int m : {0, 2}) {
    ASSERT_FALSE(members[m].generation.ok());
    EXPECT_EQ(Code::kFailedPrecondition, members[m].generation.status().code());
    EXPECT_NE(std::string::npos, members[m].generation.status().message().find("min world size"))
        << members[m].generation.status().message();
  }
  EXPECT_LT(waited, 2000);
}

TEST(Membership, JoinerIsAdmittedWhenTheGroupReforms) {
  InprocHub hub;
  MembershipOptions options = kFast;
  options.initial_world = 2;
  auto members = Start(hub, 2, options);
  FormAll(members, {0, 1}, 0, 5000);
  ASSERT_TRUE(members[0].generation.ok());
  ASSERT_TRUE(members[1].generation.ok());
  members[0].membership->SetCommittedStep(10);
  members[1].membership->SetCommittedStep(10);
  // A third process arrives; it must not form a generation of its own.
  Member joiner;
  joiner.transport = hub.Join(testing::kJob, 7);
  joiner.membership = std::make_unique<Membership>(joiner.transport.get(), options);
  std::thread join_thread(
      [&] { joiner.generation = joiner.membership->Form(0, Deadline::InMillis(5000)); });
  while (members[0].membership->Joining() == 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(uint64_t{1} << 7, members[0].membership->Joining());
  FormAll(members, {0, 1}, 1, 5000);
  join_thread.join();
  ASSERT_TRUE(joiner.generation.ok()) << joiner.generation.status().ToString();
  for (auto* g : {&members[0].generation, &members[1].generation, &joiner.generation}) {
    ASSERT_TRUE(g->ok());
    EXPECT_EQ(2u, (*g)->id);
    EXPECT_EQ((std::vector<uint16_t>{0, 1, 7}), (*g)->members);
    EXPECT_EQ(0, (*g)->root);  // a member with state, never the joiner
  }
}

}  // namespace
}  // namespace wla3::collective
