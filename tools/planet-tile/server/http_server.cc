#include "http_server.h"

#include <atomic>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <csignal>
#include <optional>
#include <stdexcept>
#include <thread>
#include <vector>

#include "planet/version.h"

namespace planet::server {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;

namespace {

constexpr std::uint32_t kHeaderLimit = 8192;  // bytes of request line + header fields
constexpr std::uint64_t kBodyLimit = 64 * 1024;
// The Server header: the software and its version (planet/version.h).
constexpr const char kServerName[] = "planet-tile/" PLANET_VERSION_STRING;

std::string_view Sv(beast::string_view s) { return {s.data(), s.size()}; }
beast::string_view Bsv(std::string_view s) { return {s.data(), s.size()}; }

// The Date header, formatted once per second per thread.
const std::string& CurrentHttpDate() {
  thread_local std::int64_t second = -1;
  thread_local std::string text;
  const std::int64_t now = std::chrono::duration_cast<std::chrono::seconds>(
                               std::chrono::system_clock::now().time_since_epoch())
                               .count();
  if (now != second) {
    second = now;
    text = HttpDate(now);
  }
  return text;
}

}  // namespace

struct HttpServer::Impl {
  std::shared_ptr<const TileService> service;
  ServerOptions options;
  std::unique_ptr<net::io_context> ioc;
  // The acceptor, timers and signals run on one strand: Stop() and the
  // accept loop never race.
  std::optional<net::strand<net::io_context::executor_type>> control;
  std::optional<tcp::acceptor> acceptor;
  std::optional<net::steady_timer> retry_timer, grace_timer;
  std::optional<net::signal_set> signals;
  std::atomic<bool> stopping{false};
  std::atomic<int> open{0}, busy{0};
  std::atomic<std::uint64_t> connections{0}, refused{0}, timeouts{0};
  std::chrono::steady_clock::time_point stop_started;

  void Accept();
  void BeginStop();
  void WaitForQuiet();

  ~Impl() {
    // Pending handlers own the sessions, which count themselves out of
    // `open`: destroy them while the counters still exist.
    signals.reset();
    grace_timer.reset();
    retry_timer.reset();
    acceptor.reset();
    control.reset();
    ioc.reset();
  }
};

namespace {

// One client connection: read a request, answer it, repeat while keep-alive.
class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket&& socket, HttpServer::Impl& server)
      : server_(server), stream_(std::move(socket)) {
    server_.open.fetch_add(1, std::memory_order_relaxed);
  }
  ~Session() { server_.open.fetch_sub(1, std::memory_order_relaxed); }

  void Start(bool refuse) {
    net::dispatch(stream_.get_executor(), [self = shared_from_this(), refuse] {
      if (refuse) {
        self->response_ = TileService::Error(503, "the server has too many open connections");
        self->Send(false, 11);
      } else {
        self->Read();
      }
    });
  }

 private:
  void Read() {
    parser_.emplace();
    parser_->header_limit(kHeaderLimit);
    parser_->body_limit(kBodyLimit);
    // One deadline for idling and for sending the whole request head: a
    // client that trickles bytes is closed when it runs out.
    stream_.expires_after(std::chrono::seconds(server_.options.request_timeout_s));
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&Session::OnRead, shared_from_this()));
  }

  void OnRead(beast::error_code ec, std::size_t) {
    if (ec == http::error::end_of_stream) return Close();
    if (ec == beast::error::timeout) {
      server_.timeouts.fetch_add(1, std::memory_order_relaxed);
      return;  // the stream closed the socket
    }
    if (ec == http::error::header_limit) {
      return Refuse(431, "request head is larger than " + std::to_string(kHeaderLimit) + " bytes");
    }
    if (ec == http::error::body_limit) {
      return Refuse(413, "request body is larger than " + std::to_string(kBodyLimit) + " bytes");
    }
    if (ec) {
      if (ec.category() == http::make_error_code(http::error::bad_target).category() &&
          ec != http::error::partial_message) {
        return Refuse(400, "malformed HTTP request: " + ec.message());
      }
      return Close();  // the connection failed
    }
    const auto& req = parser_->get();
    Request request;
    request.method = Sv(req.method_string());
    request.target = Sv(req.target());
    request.host = Sv(req[http::field::host]);
    request.if_none_match = Sv(req[http::field::if_none_match]);
    request.range = Sv(req[http::field::range]);
    request.if_range = Sv(req[http::field::if_range]);
    server_.busy.fetch_add(1, std::memory_order_relaxed);
    counted_busy_ = true;
    response_ = server_.service->Handle(request);
    ++served_;
    const bool keep = req.keep_alive() && !server_.stopping.load(std::memory_order_relaxed) &&
                      served_ < server_.options.max_requests_per_connection;
    Send(keep, req.version());
  }

  // Answers a request that could not be parsed, then closes.
  void Refuse(int status, const std::string& message) {
    response_ = TileService::Error(status, message);
    server_.busy.fetch_add(1, std::memory_order_relaxed);
    counted_busy_ = true;
    Send(false, 11);
  }

  void Send(bool keep_alive, unsigned version) {
    res_.emplace();
    auto& res = *res_;
    res.version(version);
    res.result(static_cast<unsigned>(response_.status));
    res.set(http::field::server, kServerName);
    res.set(http::field::date, Bsv(CurrentHttpDate()));
    res.set(http::field::access_control_allow_origin, "*");
    res.set(http::field::access_control_expose_headers,
            "ETag, Content-Length, Content-Range, Accept-Ranges");
    res.set("X-Content-Type-Options", "nosniff");
    for (const auto& [name, value] : response_.headers) res.set(Bsv(name), Bsv(value));
    const std::string_view body = response_.body();
    const bool no_body = response_.status == 304 || response_.status == 204;
    if (!no_body) res.content_length(body.size());
    if (!no_body && !response_.head) {
      res.body() = beast::span<const char>(body.data(), body.size());
    }
    res.keep_alive(keep_alive);
    stream_.expires_after(std::chrono::seconds(server_.options.write_timeout_s));
    http::async_write(stream_, res,
                      [self = shared_from_this(), keep_alive](beast::error_code ec, std::size_t) {
                        self->OnWrite(ec, keep_alive);
                      });
  }

  void OnWrite(beast::error_code ec, bool keep_alive) {
    if (counted_busy_) {
      server_.busy.fetch_sub(1, std::memory_order_relaxed);
      counted_busy_ = false;
    }
    res_.reset();
    response_ = Response();
    if (ec == beast::error::timeout) {
      server_.timeouts.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (ec || !keep_alive) return Close();
    Read();
  }

  void Close() {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    stream_.close();
  }

  HttpServer::Impl& server_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_{kHeaderLimit};
  std::optional<http::request_parser<http::string_body>> parser_;
  Response response_;
  std::optional<http::response<http::span_body<const char>>> res_;
  int served_ = 0;
  bool counted_busy_ = false;
};

}  // namespace

void HttpServer::Impl::Accept() {
  acceptor->async_accept(net::make_strand(*ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (!acceptor || !acceptor->is_open()) return;
    if (ec) {
      // Out of descriptors or memory: try again shortly rather than spin.
      retry_timer->expires_after(std::chrono::milliseconds(50));
      retry_timer->async_wait([this](beast::error_code e) {
        if (!e) Accept();
      });
      return;
    }
    beast::error_code ignored;
    socket.set_option(tcp::no_delay(true), ignored);
    connections.fetch_add(1, std::memory_order_relaxed);
    const bool refuse = open.load(std::memory_order_relaxed) >= options.max_connections;
    if (refuse) refused.fetch_add(1, std::memory_order_relaxed);
    std::make_shared<Session>(std::move(socket), *this)->Start(refuse);
    Accept();
  });
}

void HttpServer::Impl::BeginStop() {
  if (stopping.exchange(true)) return;
  beast::error_code ignored;
  if (acceptor) acceptor->close(ignored);
  retry_timer->cancel();
  if (signals) signals->cancel(ignored);
  stop_started = std::chrono::steady_clock::now();
  WaitForQuiet();
}

// Lets responses being written finish (2 s at most), then stops the loop.
void HttpServer::Impl::WaitForQuiet() {
  if (busy.load() == 0 || std::chrono::steady_clock::now() - stop_started > std::chrono::seconds(2)) {
    ioc->stop();
    return;
  }
  grace_timer->expires_after(std::chrono::milliseconds(10));
  grace_timer->async_wait([this](beast::error_code) { WaitForQuiet(); });
}

HttpServer::HttpServer(std::shared_ptr<const TileService> service, const ServerOptions& options)
    : impl_(std::make_unique<Impl>()) {
  if (options.port < 0 || options.port > 65535) {
    throw std::invalid_argument("port " + std::to_string(options.port) + " is outside 0..65535");
  }
  if (options.threads < 0 || options.threads > 1024) {
    throw std::invalid_argument("threads " + std::to_string(options.threads) +
                                " is outside 0..1024");
  }
  if (options.request_timeout_s < 1 || options.write_timeout_s < 1 ||
      options.max_connections < 1 || options.max_requests_per_connection < 1) {
    throw std::invalid_argument("timeouts and connection limits must be at least 1");
  }
  Impl& s = *impl_;
  s.service = std::move(service);
  s.options = options;
  if (s.options.threads == 0) {
    s.options.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  }
  s.ioc = std::make_unique<net::io_context>(s.options.threads);
  s.control.emplace(net::make_strand(*s.ioc));
  s.retry_timer.emplace(*s.control);
  s.grace_timer.emplace(*s.control);
  const std::string where = options.host + ":" + std::to_string(options.port);
  beast::error_code ec;
  tcp::endpoint endpoint;
  const net::ip::address address = net::ip::make_address(options.host, ec);
  if (!ec) {
    endpoint = tcp::endpoint(address, static_cast<unsigned short>(options.port));
  } else {
    // A host name ("localhost"): its first address.
    tcp::resolver resolver(*s.ioc);
    const auto found = resolver.resolve(options.host, std::to_string(options.port),
                                        tcp::resolver::passive | tcp::resolver::numeric_service,
                                        ec);
    if (ec || found.empty()) {
      throw std::runtime_error("cannot listen on " + where + ": cannot resolve '" +
                               options.host + "'" + (ec ? ": " + ec.message() : ""));
    }
    endpoint = found.begin()->endpoint();
  }
  s.acceptor.emplace(*s.control);
  auto check = [&](const char* step) {
    if (ec) throw std::runtime_error("cannot listen on " + where + ": " + step + ": " + ec.message());
  };
  s.acceptor->open(endpoint.protocol(), ec);
  check("open");
  s.acceptor->set_option(net::socket_base::reuse_address(true), ec);
  check("set SO_REUSEADDR");
  if (options.reuse_port) {
    using ReusePort = net::detail::socket_option::boolean<SOL_SOCKET, SO_REUSEPORT>;
    s.acceptor->set_option(ReusePort(true), ec);
    check("set SO_REUSEPORT");
  }
  s.acceptor->bind(endpoint, ec);
  check("bind");
  s.acceptor->listen(net::socket_base::max_listen_connections, ec);
  check("listen");
}

HttpServer::~HttpServer() = default;

int HttpServer::port() const { return impl_->acceptor->local_endpoint().port(); }

void HttpServer::Run(bool handle_signals) {
  Impl& s = *impl_;
  if (handle_signals) {
    s.signals.emplace(*s.control, SIGINT, SIGTERM);
    s.signals->async_wait([&s](beast::error_code ec, int) {
      if (!ec) s.BeginStop();
    });
  }
  net::post(*s.control, [&s] { s.Accept(); });
  std::vector<std::thread> workers;
  for (int i = 1; i < s.options.threads; ++i) workers.emplace_back([&s] { s.ioc->run(); });
  s.ioc->run();
  for (std::thread& t : workers) t.join();
}

void HttpServer::Stop() {
  Impl& s = *impl_;
  net::post(*s.control, [&s] { s.BeginStop(); });
}

ServerCounters HttpServer::counters() const {
  return {impl_->connections.load(), impl_->refused.load(), impl_->timeouts.load()};
}

}  // namespace planet::server
