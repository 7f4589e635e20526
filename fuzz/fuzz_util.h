// Plumbing shared by the libFuzzer targets of fuzz/ (docs/reliability.md).
//
// Each target feeds one parser of outside data with the fuzzer's bytes,
// accepts only the errors that parser documents (InputError, HttpError,
// std::invalid_argument...) and checks what it returns; any other
// exception, a sanitizer report, a leak or a broken invariant (Fail) is a
// finding, and libFuzzer saves the input that caused it.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

namespace planet::fuzz {

/// A directory of this process's own under $TMPDIR (or /tmp), created on
/// first use and removed at exit: targets whose parser reads a path write
/// each input there.
inline const std::filesystem::path& ScratchDirectory() {
  static const std::filesystem::path dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::filesystem::path d = std::filesystem::path(tmp && *tmp ? tmp : "/tmp") /
                              ("planet_fuzz_" + std::to_string(getpid()));
    std::filesystem::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(ScratchDirectory(), ec);
    });
    return d;
  }();
  return dir;
}

/// Writes `size` bytes at `data` to the file `name` of ScratchDirectory()
/// (replacing it) and returns its path.
inline std::string WriteScratchFile(const std::string& name, const std::uint8_t* data,
                                    std::size_t size) {
  const std::string path = (ScratchDirectory() / name).string();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", path.c_str());
    std::abort();
  }
  return path;
}

/// The input as text.
inline std::string_view AsText(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// Reports a broken invariant and stops: libFuzzer saves the input.
[[noreturn]] inline void Fail(const std::string& what) {
  std::fprintf(stderr, "fuzz invariant broken: %s\n", what.c_str());
  std::abort();
}

}  // namespace planet::fuzz
