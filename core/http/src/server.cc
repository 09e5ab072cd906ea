#include "wla3/http/server.h"

#include <httplib.h>

#include <sys/socket.h>

#include <charconv>
#include <exception>
#include <thread>

#include "wla3/common/clock.h"
#include "wla3/common/log.h"

namespace wla3::http {

Expected<Address> ParseAddress(std::string_view text) {
  const std::string shown = "'" + std::string(text) + "'";
  const size_t colon = text.rfind(':');
  if (colon == std::string_view::npos)
    return Status::InvalidArgument("listen address " + shown + " is not HOST:PORT");
  Address a;
  std::string_view host = text.substr(0, colon), port = text.substr(colon + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  else if (host.find(':') != std::string_view::npos)
    return Status::InvalidArgument("listen address " + shown +
                                   ": an IPv6 host goes in brackets, [::1]:PORT");
  a.host = host.empty() ? "127.0.0.1" : std::string(host);
  int value = -1;
  auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (port.empty() || ec != std::errc() || end != port.data() + port.size() || value < 0 ||
      value > 65535)
    return Status::InvalidArgument("listen address " + shown + ": port '" + std::string(port) +
                                   "' is not a number within 0..65535");
  a.port = value;
  return a;
}

Status ServerOptions::Validate() const {
  if (threads < 1 || threads > 64)
    return Status::InvalidArgument("http: threads " + std::to_string(threads) +
                                   " is not within 1..64");
  if (read_timeout_ms < 1 || write_timeout_ms < 1)
    return Status::InvalidArgument("http: read and write timeouts must be positive");
  if (max_request_bytes < 1024)
    return Status::InvalidArgument("http: max_request_bytes must be at least 1024");
  return Status::Ok();
}

struct Server::Impl {
  httplib::Server server;
  std::thread thread;
};

namespace {
std::chrono::microseconds Micros(int64_t ms) { return std::chrono::milliseconds(ms); }
}  // namespace

Server::Server(ServerOptions options) : options_(options), impl_(std::make_unique<Impl>()) {
  httplib::Server& s = impl_->server;
  const int threads = options_.threads;
  s.new_task_queue = [threads] { return new httplib::ThreadPool(size_t(threads)); };
  s.set_read_timeout(Micros(options_.read_timeout_ms));
  s.set_write_timeout(Micros(options_.write_timeout_ms));
  s.set_keep_alive_max_count(20);
  s.set_keep_alive_timeout(5);
  s.set_payload_max_length(options_.max_request_bytes);
  // SO_REUSEADDR only: cpp-httplib's default SO_REUSEPORT would let a second process bind
  // the same port and silently take half of its requests.
  s.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  // Read-only: every method that could change something is refused by name.
  const auto refuse = [](const httplib::Request& req, httplib::Response& res) {
    res.status = 405;
    res.set_header("Allow", "GET, HEAD");
    res.set_content("method " + req.method + " is not allowed: this endpoint is read-only\n",
                    "text/plain; charset=utf-8");
  };
  s.Post(".*", refuse);
  s.Put(".*", refuse);
  s.Patch(".*", refuse);
  s.Delete(".*", refuse);
  s.Options(".*", refuse);
  s.set_default_headers({{"X-Content-Type-Options", "nosniff"}, {"Cache-Control", "no-store"}});
  s.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (res.body.empty() && res.status == 404)
      res.set_content("no such page: " + req.path + "\n", "text/plain; charset=utf-8");
  });
}

Server::~Server() { Stop(); }

void Server::Get(const std::string& pattern, Handler handler) {
  impl_->server.Get(
      pattern, [handler = std::move(handler)](const httplib::Request& req, httplib::Response& res) {
        Request r;
        r.path = req.path;
        for (size_t i = 1; i < req.matches.size(); ++i) r.captures.push_back(req.matches[i].str());
        for (const auto& [k, v] : req.params) r.query.emplace(k, v);  // emplace keeps the first
        Response out;
        try {
          out = handler(r);
        } catch (const std::exception& e) {
          out = Text(std::string("internal error: ") + e.what() + "\n", 500);
        }
        // A whole answer to a byte-range request (a browser seeking in a video): left
        // unset, httplib answers 206 with the ranges it cut from the body.
        if (!(out.status == 200 && !req.ranges.empty())) res.status = out.status;
        res.set_content(std::move(out.body), out.content_type.c_str());
      });
}

Status Server::Start(const Address& address) {
  WLA3_RETURN_IF_ERROR(options_.Validate());
  if (impl_->thread.joinable()) return Status::FailedPrecondition("http: already started");
  httplib::Server& s = impl_->server;
  const std::string where = address.host + ":" + std::to_string(address.port);
  if (address.port == 0) {
    port_ = s.bind_to_any_port(address.host);
    if (port_ <= 0) {
      port_ = 0;
      return Status::Unavailable("http: cannot bind " + where);
    }
  } else {
    if (!s.bind_to_port(address.host, address.port))
      return Status::Unavailable("http: cannot bind " + where +
                                 " (in use, not an address of this host, or no permission)");
    port_ = address.port;
  }
  impl_->thread = std::thread([this] {
    if (!impl_->server.listen_after_bind())
      WLA3_LOG(kWarning, "http") << "listener on port " << port_ << " stopped with an error";
  });
  // stop() is a no-op until the listener runs, so Stop() right after Start() would hang
  // on join without this wait.
  const Deadline ready = Deadline::InMillis(5000);
  while (!s.is_running() && !ready.Expired())
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  if (!s.is_running()) return Status::Unavailable("http: listener on " + where + " did not start");
  return Status::Ok();
}

void Server::Stop() {
  if (!impl_ || !impl_->thread.joinable()) return;
  impl_->server.stop();
  impl_->thread.join();
}

}  // namespace wla3::http
