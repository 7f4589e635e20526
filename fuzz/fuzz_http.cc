// The server's URL, query and header parsing (tools/planet-tile/server/
// http_util.h): every parser on the same text. Only HttpError with the
// documented status may come out, and what is returned must satisfy the
// parsers' contracts (segments without '/', '.' or '..'; a range inside
// the representation; numbers finite and in range).
#include <cmath>
#include <cstdint>
#include <cstring>

#include "fuzz_util.h"
#include "http_util.h"

using planet::fuzz::Fail;
using namespace planet::server;

namespace {

void CheckTarget(std::string_view text) {
  try {
    const Target t = ParseTarget(text);
    for (const std::string& s : t.segments) {
      if (s.empty() || s == "." || s == ".." ||
          s.find_first_of(std::string_view("/\\\0", 3)) != std::string::npos) {
        Fail("ParseTarget returned segment '" + s + "'");
      }
    }
    if (t.query.size() > kMaxQueryParameters) Fail("ParseTarget returned too many parameters");
    if (text.size() > kMaxTargetLength) Fail("ParseTarget accepted an over-long target");
    try {
      (void)t.Param("lat");
      t.AllowOnly({"lat", "lon", "level", "points", "v"});
    } catch (const HttpError& e) {
      if (e.status != 400) Fail("Target: status " + std::to_string(e.status));
    }
  } catch (const HttpError& e) {
    if (e.status != 400 && e.status != 414) Fail("ParseTarget: status " + std::to_string(e.status));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // The first two bytes: a representation size for ParseRange.
  if (size < 2) return 0;
  const std::uint64_t representation = data[0] | (std::uint64_t{data[1]} << 8);
  const std::string_view text = planet::fuzz::AsText(data + 2, size - 2);

  CheckTarget(text);
  for (bool plus : {false, true}) {
    const auto decoded = PercentDecode(text, plus);
    if (decoded && decoded->size() > text.size()) Fail("PercentDecode grew its input");
  }

  const RangeRequest r = ParseRange(text, representation);
  if (r.range && (r.unsatisfiable || r.range->length == 0 ||
                  r.range->first + r.range->length > representation)) {
    Fail("ParseRange returned a range outside " + std::to_string(representation) + " bytes");
  }
  (void)IfNoneMatchMatches(text, "\"1f2-0badc0de\"");

  try {
    if (!std::isfinite(ParseNumber(text, "n"))) Fail("ParseNumber returned a non-finite value");
  } catch (const HttpError& e) {
    if (e.status != 400) Fail("ParseNumber: status " + std::to_string(e.status));
  }
  try {
    const std::int64_t v = ParseInteger(text, "i", -5, 1000000000);
    if (v < -5 || v > 1000000000) Fail("ParseInteger returned a value out of range");
  } catch (const HttpError& e) {
    if (e.status != 400) Fail("ParseInteger: status " + std::to_string(e.status));
  }
  try {
    const auto [lat, lon] = ParseLatLon(text, "p");
    if (!(lat >= -90 && lat <= 90 && lon >= -360 && lon <= 360)) {
      Fail("ParseLatLon returned a place out of range");
    }
  } catch (const HttpError& e) {
    if (e.status != 400) Fail("ParseLatLon: status " + std::to_string(e.status));
  }
  try {
    const std::int64_t v = ParseCanonicalIndex(text, "x");
    if (v < 0 || std::to_string(v) != text) Fail("ParseCanonicalIndex accepted another spelling");
  } catch (const HttpError& e) {
    if (e.status != 400) Fail("ParseCanonicalIndex: status " + std::to_string(e.status));
  }
  (void)AcceptsGzip(text);
  {
    // Framing: lines "t..." (Transfer-Encoding), "c..." (Content-Length),
    // "h..." (Host); the first byte's low bit picks HTTP/1.0 or 1.1.
    RequestFraming f;
    f.version = (data[0] & 1) ? 10 : 11;
    std::string_view rest = text;
    while (!rest.empty()) {
      const std::size_t nl = rest.find('\n');
      const std::string_view line = rest.substr(0, nl);
      if (!line.empty()) {
        const std::string_view value = line.substr(1);
        if (line[0] == 't') f.transfer_encoding.push_back(value);
        if (line[0] == 'c') f.content_length.push_back(value);
        if (line[0] == 'h') f.host.push_back(value);
      }
      if (nl == std::string_view::npos) break;
      rest.remove_prefix(nl + 1);
    }
    try {
      CheckFraming(f);
      if (!f.transfer_encoding.empty() && !f.content_length.empty()) {
        Fail("CheckFraming accepted Transfer-Encoding with Content-Length");
      }
      if (f.version == 11 && f.host.size() != 1) Fail("CheckFraming accepted HTTP/1.1 without one Host");
    } catch (const HttpError& e) {
      if (e.status != 400 && e.status != 501) Fail("CheckFraming: status " + std::to_string(e.status));
    }
  }
  if (size >= 10) {
    std::int64_t seconds = 0;
    std::memcpy(&seconds, data + 2, 8);
    if (HttpDate(seconds).size() > 40) Fail("HttpDate: over-long date");
  }
  return 0;
}
