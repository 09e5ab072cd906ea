#include "wla3/http/server.h"

#include <gtest/gtest.h>
#include <httplib.h>

#include <stdexcept>

namespace wla3::http {
namespace {

TEST(ParseAddress, ReadsHostAndPortAndDefaultsToLoopback) {
  auto a = ParseAddress("0.0.0.0:8080");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->host, "0.0.0.0");
  EXPECT_EQ(a->port, 8080);
  a = ParseAddress(":0");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->host, "127.0.0.1");
  EXPECT_EQ(a->port, 0);
  a = ParseAddress("[::1]:9464");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->host, "::1");
}

TEST(ParseAddress, NamesWhatIsWrong) {
  for (const char* bad : {"8080", "host:", "host:http", "host:70000", "::1:80", "h:-1"}) {
    auto a = ParseAddress(bad);
    ASSERT_FALSE(a.ok()) << bad;
    EXPECT_EQ(a.status().code(), Code::kInvalidArgument);
    EXPECT_NE(a.status().message().find(bad), std::string::npos) << a.status().message();
  }
}

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_.Get("/hello", [](const Request&) { return Text("hi\n"); });
    server_.Get(R"(/items/([a-z0-9-]+))", [](const Request& r) {
      const auto it = r.query.find("x");
      return Json("{\"id\":\"" + r.captures.at(0) + "\",\"x\":\"" +
                  (it == r.query.end() ? "" : it->second) + "\"}");
    });
    server_.Get("/throws", [](const Request&) -> Response { throw std::runtime_error("boom"); });
    ASSERT_TRUE(server_.Start(Address{"127.0.0.1", 0}).ok());
    ASSERT_GT(server_.port(), 0);
  }
  httplib::Client Client() {
    httplib::Client c("127.0.0.1", server_.port());
    c.set_read_timeout(5);
    return c;
  }
  Server server_;
};

TEST_F(ServerTest, AnswersRoutesWithCapturesAndQueries) {
  auto c = Client();
  auto r = c.Get("/hello");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body, "hi\n");
  EXPECT_EQ(r->get_header_value("X-Content-Type-Options"), "nosniff");
  r = c.Get("/items/job-7?x=1&x=2");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->body, "{\"id\":\"job-7\",\"x\":\"1\"}");
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
  auto head = c.Head("/hello");
  ASSERT_TRUE(head);
  EXPECT_EQ(head->status, 200);
}

TEST_F(ServerTest, RefusesWhatIsNotAReadAndSaysWhy) {
  auto c = Client();
  auto r = c.Get("/nowhere");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  EXPECT_NE(r->body.find("/nowhere"), std::string::npos);
  r = c.Post("/hello", "x", "text/plain");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 405);
  EXPECT_EQ(r->get_header_value("Allow"), "GET, HEAD");
  r = c.Delete("/items/a");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 405);
  // A handler that fails answers 500 with its reason, and the server stays up.
  r = c.Get("/throws");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 500);
  EXPECT_NE(r->body.find("boom"), std::string::npos);
  r = c.Get("/hello");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
}

TEST_F(ServerTest, RefusesOversizedRequestsAndStaysUp) {
  auto c = Client();
  // A URI beyond the bound, and a body beyond max_request_bytes.
  auto r = c.Get(("/hello?" + std::string(20000, 'a')).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 414);
  r = c.Post("/hello", std::string(200 << 10, 'b'), "text/plain");
  if (r) {
    EXPECT_EQ(r->status, 413);  // or the server closed the connection: both refuse it
  }
  r = Client().Get("/hello");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
}

TEST(Server, ABusyPortIsUnavailableNamingTheAddressAndStopAfterStartReturns) {
  Server first;
  first.Get("/", [](const Request&) { return Text("1"); });
  ASSERT_TRUE(first.Start(Address{"127.0.0.1", 0}).ok());
  Server second;
  Status s = second.Start(Address{"127.0.0.1", first.port()});
  EXPECT_EQ(s.code(), Code::kUnavailable);
  EXPECT_NE(s.message().find("127.0.0.1:" + std::to_string(first.port())), std::string::npos);
  first.Stop();
  first.Stop();  // twice is harmless
  EXPECT_FALSE(httplib::Client("127.0.0.1", first.port()).Get("/"));
}

TEST(ServerOptions, RefusesUnusableBounds) {
  ServerOptions o;
  o.threads = 0;
  EXPECT_EQ(o.Validate().code(), Code::kInvalidArgument);
  Server s(o);
  EXPECT_EQ(s.Start(Address{"127.0.0.1", 0}).code(), Code::kInvalidArgument);
}

}  // namespace
}  // namespace wla3::http
