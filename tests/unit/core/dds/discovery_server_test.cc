// The lan and tcp profiles discover through a real `fastdds discovery` server process.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <thread>

#include "test_domain.h"
#include "wla3/dds/endpoint.h"
#include "wla3_idl/dds_test_types.h"
#include "wla3_idl/dds_test_typesPubSubTypes.h"

namespace wla3::dds {
namespace {

// A discovery server child process, killed and reaped on destruction.
class DiscoveryServer {
 public:
  explicit DiscoveryServer(std::vector<std::string> args) {
    pid_ = fork();
    if (pid_ == 0) {
      setpgid(0, 0);  // its own process group, so kill reaches anything it starts
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execvp(argv[0], argv.data());
      _exit(127);
    }
  }
  ~DiscoveryServer() {
    if (pid_ > 0) {
      kill(-pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }

 private:
  pid_t pid_ = -1;
};

int UniquePort() { return 20000 + static_cast<int>(getpid() % 20000); }

void ExpectSampleCrosses(const std::string& profile, const std::string& server, int tcp_port_a = 0,
                         int tcp_port_b = 0) {
  ParticipantOptions o;
  o.domain = testing::UniqueDomain();
  o.profile = profile;
  o.discovery_server = server;
  o.interfaces = {"127.0.0.1"};
  o.tcp_listen_port = tcp_port_a;
  auto a = Participant::Create(o);
  o.tcp_listen_port = tcp_port_b;
  auto b = Participant::Create(o);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  TopicQos qos{.reliable = true, .history_depth = 4};
  auto writer = Writer<wla3_test::EchoPubSubType>::Create(**a, "test/ds", qos);
  auto reader = Reader<wla3_test::EchoPubSubType>::Create(**b, "test/ds", qos);
  ASSERT_TRUE(writer.ok() && reader.ok());
  ASSERT_TRUE((*writer)->WaitForReaders(1, Deadline::InMillis(15000)))
      << profile << " participants did not match through the discovery server";
  wla3_test::Echo e;
  e.name("n");
  e.value(42);
  ASSERT_TRUE((*writer)->Write(e).ok());
  wla3_test::Echo got;
  ASSERT_TRUE((*reader)->TakeWait(&got, Deadline::InMillis(5000)));
  EXPECT_EQ(got.value(), 42);
}

TEST(DiscoveryServer, LanProfileParticipantsMatchThroughTheServer) {
  const int port = UniquePort();
  // `fastdds discovery` is a Python wrapper around this binary; run the binary itself
  // so that killing the child kills the server.
  DiscoveryServer server(
      {"fast-discovery-server", "-i", "0", "-l", "127.0.0.1", "-p", std::to_string(port)});
  ExpectSampleCrosses("lan", "127.0.0.1:" + std::to_string(port));
}

TEST(DiscoveryServer, TcpProfileParticipantsMatchThroughATcpServer) {
  const int port = UniquePort() + 1;
  // The server's configuration, as deploy/dds/tcp-server.xml documents it, on a port of
  // this test's own.
  std::string xml;
  {
    auto in = std::ifstream(std::string(WLA3_DDS_PROFILES_DIR) + "/tcp-server.xml");
    ASSERT_TRUE(in.good());
    std::stringstream buf;
    buf << in.rdbuf();
    xml = buf.str();
  }
  for (size_t at; (at = xml.find("11812")) != std::string::npos;)
    xml.replace(at, 5, std::to_string(port));
  char path[] = "/tmp/wla3-tcp-server-XXXXXX.xml";
  const int fd = mkstemps(path, 4);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(write(fd, xml.data(), xml.size()), static_cast<ssize_t>(xml.size()));
  close(fd);
  {
    DiscoveryServer server({"fast-discovery-server", "-x", path});
    ExpectSampleCrosses("tcp", "127.0.0.1:" + std::to_string(port), port + 1, port + 2);
  }
  unlink(path);
}

}  // namespace
}  // namespace wla3::dds
