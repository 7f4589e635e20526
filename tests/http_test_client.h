// Test plumbing for `planet-tile serve`: the real process on a free loopback
// port (ServerProcess) and a raw TCP client (Client) that can play malformed,
// hostile, idle and slow clients exactly. Used by cli_serve_test.cc and the
// soak (serve_soak.cc).
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

namespace planet::testing {

using Clock = std::chrono::steady_clock;

// A running `planet-tile serve`; stopped (SIGTERM) by Stop or the destructor.
class ServerProcess {
 public:
  /// Starts `program serve args...` and waits (20 s at most) for the line
  /// naming its address.
  explicit ServerProcess(const std::vector<std::string>& args,
                         const std::string& program = PLANET_TILE_PATH) {
    int out[2];
    if (pipe(out) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      // Dies with the test: an orphaned server would hold the test's output
      // pipe open and stall CTest.
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      dup2(out[1], 1);
      close(out[0]);
      close(out[1]);
      std::vector<char*> argv{const_cast<char*>(program.c_str()), const_cast<char*>("serve")};
      for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(program.c_str(), argv.data());
      _exit(127);
    }
    close(out[1]);
    out_ = out[0];
    // The first line names the address: "planet-tile serve: http://127.0.0.1:PORT/ ...".
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    while (output_.find('\n') == std::string::npos && Clock::now() < deadline && !eof_) {
      ReadSome(100);
    }
    const std::size_t at = output_.find("http://127.0.0.1:");
    if (at != std::string::npos) port_ = std::atoi(output_.c_str() + at + 17);
  }
  ~ServerProcess() { Stop(); }

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  const std::string& output() const { return output_; }

  // `signal` (SIGTERM or SIGINT), then the exit status (or 128 + signal);
  // the rest of the output lands in output().
  int Stop(int signal = SIGTERM) {
    if (pid_ <= 0) return status_;
    kill(pid_, signal);
    while (ReadSome(5000)) {
    }
    int st = 0;
    waitpid(pid_, &st, 0);
    close(out_);
    pid_ = -1;
    status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    return status_;
  }

 private:
  bool ReadSome(int timeout_ms) {
    pollfd p{out_, POLLIN, 0};
    if (poll(&p, 1, timeout_ms) <= 0) return false;
    char buf[4096];
    const ssize_t n = read(out_, buf, sizeof buf);
    if (n <= 0) {
      eof_ = true;
      return false;
    }
    output_.append(buf, static_cast<std::size_t>(n));
    return true;
  }
  pid_t pid_ = -1;
  int out_ = -1, port_ = 0, status_ = -1;
  bool eof_ = false;
  std::string output_;
};

// A raw TCP client.
class Client {
 public:
  explicit Client(int port) {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      close(fd_);
      fd_ = -1;
    }
    const int one = 1;
    if (fd_ >= 0) setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  }
  ~Client() {
    if (fd_ >= 0) close(fd_);
  }
  bool ok() const { return fd_ >= 0; }
  bool Send(const std::string& bytes) {
    return fd_ >= 0 && ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL) ==
                           static_cast<ssize_t>(bytes.size());
  }
  // Reads until `n` bytes are buffered, the peer closes, or the timeout.
  // Returns whether the connection is still open.
  bool ReadFor(int timeout_ms, std::size_t want = SIZE_MAX) {
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    while (buffer_.size() < want) {
      const int left = static_cast<int>(
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count());
      if (left <= 0) return true;
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, left) <= 0) return true;
      char buf[65536];
      const ssize_t n = recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) return false;
      buffer_.append(buf, static_cast<std::size_t>(n));
    }
    return true;
  }

  struct Reply {
    int status = 0;
    std::map<std::string, std::string> headers;  // names lower-cased
    std::string body;
  };
  // Reads one complete response (Content-Length framed, or head only for
  // HEAD/304/204). status 0 when none arrived in time.
  Reply ReadReply(bool head = false, int timeout_ms = 10000) {
    Reply r;
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    std::size_t end;
    while ((end = buffer_.find("\r\n\r\n")) == std::string::npos) {
      if (Clock::now() > deadline || !ReadFor(100, buffer_.size() + 1)) {
        if (buffer_.find("\r\n\r\n") == std::string::npos) return r;
      }
    }
    const std::string head_text = buffer_.substr(0, end);
    std::size_t line_end = head_text.find("\r\n");
    r.status = std::atoi(head_text.c_str() + 9);
    while (line_end != std::string::npos) {
      const std::size_t next = head_text.find("\r\n", line_end + 2);
      const std::string line = head_text.substr(line_end + 2, next - line_end - 2);
      const std::size_t colon = line.find(':');
      std::string name = line.substr(0, colon);
      for (char& c : name) c = static_cast<char>(std::tolower(c));
      r.headers[name] = line.substr(colon + 2);
      line_end = next;
    }
    std::size_t length = 0;
    if (!head && r.status != 304 && r.status != 204 && r.headers.count("content-length")) {
      length = std::stoul(r.headers["content-length"]);
    }
    while (buffer_.size() < end + 4 + length && Clock::now() < deadline) {
      if (!ReadFor(100, end + 4 + length)) break;
    }
    r.body = buffer_.substr(end + 4, length);
    buffer_.erase(0, std::min(buffer_.size(), end + 4 + length));
    return r;
  }

 private:
  int fd_ = -1;
  std::string buffer_;
};

/// A GET request for `target` with Host and the header lines `extra`.
inline std::string Get(const std::string& target, const std::string& extra = "") {
  return "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n" + extra + "\r\n";
}

/// Get on a fresh connection, and its reply.
inline Client::Reply Fetch(int port, const std::string& target, const std::string& extra = "") {
  Client c(port);
  c.Send(Get(target, extra));
  return c.ReadReply();
}

}  // namespace planet::testing
