// A read-only HTTP endpoint: GET (and HEAD) routes answered on a bounded pool of threads.
// A 200 answer to a request with a Range header is sent as 206 with those byte ranges of
// the body (how browsers fetch and seek in videos).
// Everything else is refused (405), and requests are bounded in size and time, so that a
// hostile or stalled client cannot hold the process.
//
//   http::Server server;
//   server.Get("/metrics", [&](const http::Request&) { return http::Text(Render()); });
//   server.Get(R"(/api/jobs/([^/]+))", [&](const http::Request& r) { ... r.captures[0] ... });
//   WLA3_ASSIGN_OR_RETURN(http::Address addr, http::ParseAddress("127.0.0.1:8080"));
//   WLA3_RETURN_IF_ERROR(server.Start(addr));   // port 0: any free port, see port()
//   ... server.Stop();
//
// Thread-safety: routes must be added before Start(); handlers run on the server's
// threads, several at once, and must be thread-safe. Start/Stop from one thread.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::http {

struct Address {
  std::string host;  // an IPv4 or IPv6 literal, or a host name
  int port = 0;      // 0: any free port
};
// "HOST:PORT", "[V6]:PORT" or ":PORT" (host 127.0.0.1: loopback unless asked otherwise).
// Errors: InvalidArgument naming the text and what is wrong with it.
Expected<Address> ParseAddress(std::string_view text);

struct Request {
  std::string path;
  std::vector<std::string> captures;         // the route pattern's groups, in order
  std::map<std::string, std::string> query;  // ?key=value, the first of each key
};

struct Response {
  int status = 200;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
};
inline Response Text(std::string body, int status = 200) {
  return Response{status, "text/plain; charset=utf-8", std::move(body)};
}
inline Response Json(std::string body, int status = 200) {
  return Response{status, "application/json", std::move(body)};
}
inline Response Html(std::string body) {
  return Response{200, "text/html; charset=utf-8", std::move(body)};
}

using Handler = std::function<Response(const Request&)>;

struct ServerOptions {
  int threads = 4;                      // concurrent requests. REQUIRES: 1..64
  int64_t read_timeout_ms = 5000;       // a client that sends nothing for this long is dropped
  int64_t write_timeout_ms = 5000;      // a client that reads nothing for this long is dropped
  size_t max_request_bytes = 64 << 10;  // request line + headers + body
  Status Validate() const;
};

class Server {
 public:
  explicit Server(ServerOptions options = {});
  ~Server();  // Stop()
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // `pattern` is an ECMAScript regular expression matched against the whole path; its
  // groups become Request::captures. A handler that throws answers 500 with the reason.
  void Get(const std::string& pattern, Handler handler);

  // Binds and starts serving. Errors: InvalidArgument (options), Unavailable (the address
  // cannot be bound: in use, not local, no permission), naming the address.
  Status Start(const Address& address);
  // The bound port (the chosen one when Start was given 0); 0 before Start.
  int port() const { return port_; }
  // Stops accepting, waits for the requests in flight (each bounded by the timeouts).
  void Stop();

 private:
  struct Impl;
  ServerOptions options_;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
};

}  // namespace wla3::http
