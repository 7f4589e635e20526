// planet-tile serve: parsing of what a client sends (request targets, query
// strings, numbers, Range and If-None-Match headers). Pure functions with no
// I/O, so each can be tested and fuzzed alone. Every parser either returns
// the parsed value or throws HttpError with the status and message the
// client gets; none reads outside its input or allocates without bound.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace planet::server {

/// A request the server refuses: the HTTP status and a one-line message
/// (sent as {"error": message, "status": status}).
struct HttpError : std::runtime_error {
  HttpError(int code, const std::string& message) : std::runtime_error(message), status(code) {}
  int status;
};

/// The longest request target accepted, bytes (longer: 414).
inline constexpr std::size_t kMaxTargetLength = 2048;
/// The most query parameters accepted in one request (more: 400).
inline constexpr std::size_t kMaxQueryParameters = 16;

/// A request target split into its decoded path segments and its query.
struct Target {
  /// The path's segments between '/', each percent-decoded: "/tiles/0/1"
  /// gives {"tiles", "0", "1"}; "/" gives {}.
  std::vector<std::string> segments;
  /// The query's (name, value) pairs in order, percent-decoded ('+' is a
  /// space in values, as HTML forms send it).
  std::vector<std::pair<std::string, std::string>> query;
  /// Whether any path segment held a % escape ("/tiles/%30/..."), and
  /// whether the path ended in '/': spellings a canonical URL has not.
  bool escaped = false;
  bool trailing_slash = false;

  /// The value of parameter `name`, if given. Throws HttpError 400 when it
  /// is given more than once.
  std::optional<std::string> Param(std::string_view name) const;
  /// Throws HttpError 400 naming the first parameter not in `known`.
  void AllowOnly(std::initializer_list<std::string_view> known) const;
};

/// Parses an origin-form request target ("/path?query"). Throws HttpError:
/// 414 when longer than kMaxTargetLength; 400 when it does not start with
/// '/', holds a control character, a bad percent escape, a segment that
/// decodes to something holding '/', '\\' or NUL, a "." or ".." segment, an
/// empty segment (as in "//"), or more than kMaxQueryParameters parameters.
Target ParseTarget(std::string_view target);

/// Decodes %XX escapes (and '+' as space when `plus_is_space`). nullopt for
/// a truncated or non-hex escape.
std::optional<std::string> PercentDecode(std::string_view text, bool plus_is_space);

/// A whole string as a finite double ("1e3", "-0.5"; no spaces, no
/// "inf"/"nan", no hex). Throws HttpError 400 naming `what`.
double ParseNumber(std::string_view text, std::string_view what);
/// A whole string as a decimal integer in [lo, hi] (optional '-'; at most
/// 10 digits). Throws HttpError 400 naming `what`: malformed, or outside
/// [lo, hi] (the message gives the range).
std::int64_t ParseInteger(std::string_view text, std::string_view what, std::int64_t lo,
                          std::int64_t hi);
/// A path segment as a tile coordinate in its one canonical spelling:
/// decimal digits only, no sign, no leading zero (but "0" itself), at most
/// 10 digits. Throws HttpError 400 naming `what` ("-0", "+1", "01", "1e0").
std::int64_t ParseCanonicalIndex(std::string_view text, std::string_view what);
/// "lat,lon" in degrees: lat in [-90, 90], lon finite in [-360, 360].
/// Throws HttpError 400 naming `what`.
std::pair<double, double> ParseLatLon(std::string_view text, std::string_view what);

/// A byte range of a representation: [first, first + length).
struct ByteRange {
  std::uint64_t first = 0, length = 0;
};

/// What a Range header asks of a representation of `size` bytes.
struct RangeRequest {
  /// The range to send (206); nullopt: send the whole representation (200),
  /// because the header is absent, not a single "bytes" range, or
  /// malformed (RFC 9110 section 14.2: a server may ignore such headers).
  std::optional<ByteRange> range;
  /// The range is well-formed but lies past the end: 416.
  bool unsatisfiable = false;
};

/// Interprets a Range header value ("bytes=0-99", "bytes=100-", "bytes=-50")
/// against a representation of `size` bytes. One range only; a list of
/// several is ignored (whole representation).
RangeRequest ParseRange(std::string_view header, std::uint64_t size);

/// Whether an If-None-Match header value ("*", or a comma-separated list of
/// entity tags, weak or strong) matches the strong tag `etag` (quoted), by
/// the weak comparison RFC 9110 section 13.1.2 prescribes for it.
bool IfNoneMatchMatches(std::string_view header, std::string_view etag);

/// The header fields that delimit a request's body and say what it
/// addresses (RFC 9112 sections 3.2 and 6), as sent: one entry per field
/// line.
struct RequestFraming {
  unsigned version = 11;  ///< 10 (HTTP/1.0) or 11
  std::vector<std::string_view> transfer_encoding, content_length, host;
};

/// Checks a request's framing before its body is read (docs/server.md,
/// "HTTP/1.1 framing"); throws HttpError with the status to answer before
/// closing the connection:
/// - Transfer-Encoding on HTTP/1.0: 400;
/// - Transfer-Encoding whose final coding is not chunked ("chunked,
///   identity", "xchunked"): 400 (RFC 9112 section 6.3: the body's length
///   cannot be determined);
/// - chunked applied twice: 400 (section 7);
/// - a coding before chunked ("gzip, chunked"): 501, none is supported;
/// - Transfer-Encoding with Content-Length: 400 (section 6.1);
/// - Content-Length that is not one decimal number (or several that
///   differ): 400;
/// - HTTP/1.1 without exactly one Host field, or a Host value that is no
///   uri-host[:port] (section 3.2): 400; HTTP/1.0 may omit it.
void CheckFraming(const RequestFraming& framing);

/// Whether an Accept-Encoding value accepts gzip (RFC 9110 section 12.5.3:
/// "gzip" or "*" with a q-value above 0, "x-gzip" too).
bool AcceptsGzip(std::string_view accept_encoding);

/// An HTTP date (RFC 9110 IMF-fixdate, "Sun, 06 Nov 1994 08:49:37 GMT") for
/// `unix_seconds`.
std::string HttpDate(std::int64_t unix_seconds);

}  // namespace planet::server
