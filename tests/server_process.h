// Runs `planet-tile serve` (path from CMake: PLANET_TILE_PATH) as a child
// process on a port, for tests that talk to the real server.
#pragma once

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <vector>

namespace planet::testing {

// A running `planet-tile serve`; stopped (SIGTERM) by Stop or the destructor.
class ServerProcess {
 public:
  explicit ServerProcess(const std::vector<std::string>& args) {
    int out[2];
    if (pipe(out) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], 1);
      close(out[0]);
      close(out[1]);
      std::vector<char*> argv{const_cast<char*>(PLANET_TILE_PATH), const_cast<char*>("serve")};
      for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(PLANET_TILE_PATH, argv.data());
      _exit(127);
    }
    close(out[1]);
    out_ = out[0];
    // The first line names the address: "planet-tile serve: http://127.0.0.1:PORT/ ...".
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (output_.find('\n') == std::string::npos && std::chrono::steady_clock::now() < deadline && !eof_) {
      ReadSome(100);
    }
    const std::size_t at = output_.find("http://127.0.0.1:");
    if (at != std::string::npos) port_ = std::atoi(output_.c_str() + at + 17);
  }
  ~ServerProcess() { Stop(); }

  int port() const { return port_; }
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

}  // namespace planet::testing
