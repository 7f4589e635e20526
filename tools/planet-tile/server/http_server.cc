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
#include <cstdio>
#include <mutex>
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

// One line per request (--access-log): the Combined Log Format, then the
// pyramid generation that answered and the time taken in milliseconds.
class AccessLog {
 public:
  explicit AccessLog(const std::string& where) {
    if (where.empty()) return;
    if (where == "-") {
      file_ = stdout;
      return;
    }
    file_ = std::fopen(where.c_str(), "a");
    if (!file_) {
      throw std::runtime_error("cannot open access log '" + where + "': " + std::strerror(errno));
    }
    own_ = true;
  }
  ~AccessLog() {
    if (own_) std::fclose(file_);
  }
  AccessLog(const AccessLog&) = delete;
  AccessLog& operator=(const AccessLog&) = delete;
  bool on() const { return file_ != nullptr; }
  void Write(const std::string& line) {
    std::lock_guard lock(mutex_);
    std::fputs(line.c_str(), file_);
    std::fflush(file_);
  }

 private:
  std::FILE* file_ = nullptr;
  bool own_ = false;
  std::mutex mutex_;
};

// Client text for the log: printable ASCII, quotes and backslashes escaped,
// at most 512 bytes.
std::string LogText(std::string_view text) {
  if (text.empty()) return "-";
  std::string out;
  for (std::size_t i = 0; i < text.size() && i < 512; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    }
  }
  return out;
}

// [10/Oct/2000:13:55:36 +0000]
std::string LogDate() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  static constexpr const char* kMonths[] = {"Jan", "Feb", "Mar", "Apr", "May", "Jun",
                                            "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"};
  char text[40];
  std::snprintf(text, sizeof text, "[%02d/%s/%04d:%02d:%02d:%02d +0000]", tm.tm_mday,
                kMonths[tm.tm_mon % 12], tm.tm_year + 1900, tm.tm_hour, tm.tm_min, tm.tm_sec);
  return text;
}

}  // namespace

struct HttpServer::Impl {
  std::shared_ptr<const TileService> service;
  ServerOptions options;
  std::unique_ptr<AccessLog> log;
  // Buffer capacity held by connections between requests (/health).
  std::atomic<std::int64_t> idle_buffer_bytes{0};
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
  ~Session() {
    Charge(0);
    server_.open.fetch_sub(1, std::memory_order_relaxed);
  }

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
  // What this connection holds while it waits for a request: its input
  // buffer (at most the 8 KiB head limit) and nothing of the last response.
  std::size_t RetainedBytes() const {
    return buffer_.capacity() + response_.text.capacity() +
           (parser_ ? parser_->get().body().capacity() : 0);
  }
  // Counts `bytes` as this connection's idle buffers (0: none); no shared
  // write when nothing changed (the steady state of a tile client).
  void Charge(std::size_t bytes) {
    if (bytes == charged_) return;
    server_.idle_buffer_bytes.fetch_add(static_cast<std::int64_t>(bytes) -
                                            static_cast<std::int64_t>(charged_),
                                        std::memory_order_relaxed);
    charged_ = bytes;
  }

  void Read() {
    parser_.emplace();
    parser_->header_limit(kHeaderLimit);
    parser_->body_limit(kBodyLimit);
    Charge(RetainedBytes());
    // One deadline for idling and for sending the whole request head: a
    // client that trickles bytes is closed when it runs out.
    stream_.expires_after(std::chrono::seconds(server_.options.request_timeout_s));
    // The head first: its framing is checked before any body byte is read.
    http::async_read_header(stream_, buffer_, *parser_,
                            beast::bind_front_handler(&Session::OnHeader, shared_from_this()));
  }

  // Whether `ec` ended the read; if so, the connection was answered or closed.
  bool ReadFailed(beast::error_code ec) {
    if (!ec) return false;
    if (ec == http::error::end_of_stream) {
      Close();
    } else if (ec == beast::error::timeout) {
      server_.timeouts.fetch_add(1, std::memory_order_relaxed);  // the stream closed the socket
    } else if (ec == http::error::header_limit) {
      Refuse(431, "request head is larger than " + std::to_string(kHeaderLimit) + " bytes");
    } else if (ec == http::error::body_limit) {
      Refuse(413, "request body is larger than " + std::to_string(kBodyLimit) + " bytes");
    } else if (ec.category() == http::make_error_code(http::error::bad_target).category() &&
               ec != http::error::partial_message) {
      Refuse(400, "malformed HTTP request: " + ec.message());
    } else {
      Close();  // the connection failed
    }
    return true;
  }

  void OnHeader(beast::error_code ec, std::size_t) {
    if (server_.log->on()) started_ = std::chrono::steady_clock::now();
    if (ReadFailed(ec)) return;
    // RFC 9112 framing and Host, before the body (docs/server.md).
    const auto& req = parser_->get();
    RequestFraming framing;
    framing.version = req.version();
    for (const auto& field : req) {
      const http::field name = field.name();
      if (name == http::field::transfer_encoding) framing.transfer_encoding.push_back(Sv(field.value()));
      if (name == http::field::content_length) framing.content_length.push_back(Sv(field.value()));
      if (name == http::field::host) framing.host.push_back(Sv(field.value()));
    }
    try {
      CheckFraming(framing);
    } catch (const HttpError& e) {
      return Refuse(e.status, e.what());
    }
    if (parser_->is_done()) return OnRead({}, 0);
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&Session::OnRead, shared_from_this()));
  }

  void OnRead(beast::error_code ec, std::size_t) {
    if (ReadFailed(ec)) return;
    const auto& req = parser_->get();
    Request request;
    request.method = Sv(req.method_string());
    request.target = Sv(req.target());
    request.if_none_match = Sv(req[http::field::if_none_match]);
    request.range = Sv(req[http::field::range]);
    request.if_range = Sv(req[http::field::if_range]);
    request.accept_encoding = Sv(req[http::field::accept_encoding]);
    server_.busy.fetch_add(1, std::memory_order_relaxed);
    counted_busy_ = true;
    response_ = server_.service->Handle(request);
    ++served_;
    const bool keep = req.keep_alive() && !server_.stopping.load(std::memory_order_relaxed) &&
                      served_ < server_.options.max_requests_per_connection;
    if (server_.log->on()) Log(&req);
    Send(keep, req.version());
  }

  // Answers a request that could not be parsed, then closes.
  void Refuse(int status, const std::string& message) {
    response_ = TileService::Error(status, message);
    server_.busy.fetch_add(1, std::memory_order_relaxed);
    counted_busy_ = true;
    if (server_.log->on()) Log(parser_ && parser_->is_header_done() ? &parser_->get() : nullptr);
    Send(false, 11);
  }

  void Log(const http::request<http::string_body>* req) {
    beast::error_code ec;
    const auto remote = stream_.socket().remote_endpoint(ec);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_)
            .count();
    std::string line = ec ? "-" : remote.address().to_string();
    line += " - - " + LogDate() + " \"";
    if (req) {
      line += LogText(Sv(req->method_string())) + " " + LogText(Sv(req->target())) +
              (req->version() == 10 ? " HTTP/1.0" : " HTTP/1.1");
    } else {
      line += "-";
    }
    char tail[96];
    std::snprintf(tail, sizeof tail, "\" %d %zu", response_.status,
                  response_.head ? std::size_t{0} : response_.body().size());
    line += tail;
    line += " \"" + (req ? LogText(Sv((*req)[http::field::referer])) : "-") + "\" \"" +
            (req ? LogText(Sv((*req)[http::field::user_agent])) : "-") + "\" ";
    std::snprintf(tail, sizeof tail, "%s %.3f\n",
                  response_.generation.empty() ? "-" : response_.generation.c_str(), ms);
    line += tail;
    server_.log->Write(line);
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
    // Let go of the response's memory (a 2 MB profile must not stay with a
    // keep-alive connection): a moved-into string keeps its capacity.
    std::string().swap(response_.text);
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
  std::size_t charged_ = 0;  // bytes counted in server_.idle_buffer_bytes
  std::chrono::steady_clock::time_point started_;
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
  s.log = std::make_unique<AccessLog>(options.access_log);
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

namespace planet::server {

ConnectionStats HttpServer::connection_stats() const {
  ConnectionStats c;
  c.open = static_cast<std::uint64_t>(std::max(0, impl_->open.load(std::memory_order_relaxed)));
  c.idle_buffer_bytes = static_cast<std::uint64_t>(
      std::max<std::int64_t>(0, impl_->idle_buffer_bytes.load(std::memory_order_relaxed)));
  return c;
}

}  // namespace planet::server
