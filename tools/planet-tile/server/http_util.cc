#include "http_util.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <ctime>

namespace planet::server {

namespace {

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// A short, printable echo of client text for an error message.
std::string Quote(std::string_view text) {
  constexpr std::size_t kMax = 40;
  std::string out = "'";
  for (std::size_t i = 0; i < text.size() && i < kMax; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    out += (c >= 0x20 && c < 0x7f && c != '\'') ? static_cast<char>(c) : '?';
  }
  if (text.size() > kMax) out += "...";
  return out + "'";
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

}  // namespace

std::optional<std::string> PercentDecode(std::string_view text, bool plus_is_space) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '%') {
      if (i + 2 >= text.size()) return std::nullopt;
      const int hi = HexValue(text[i + 1]), lo = HexValue(text[i + 2]);
      if (hi < 0 || lo < 0) return std::nullopt;
      out += static_cast<char>(hi * 16 + lo);
      i += 2;
    } else if (c == '+' && plus_is_space) {
      out += ' ';
    } else {
      out += c;
    }
  }
  return out;
}

std::optional<std::string> Target::Param(std::string_view name) const {
  std::optional<std::string> found;
  for (const auto& [key, value] : query) {
    if (key != name) continue;
    if (found) throw HttpError(400, "parameter '" + std::string(name) + "' is given twice");
    found = value;
  }
  return found;
}

void Target::AllowOnly(std::initializer_list<std::string_view> known) const {
  for (const auto& entry : query) {
    bool ok = false;
    for (std::string_view k : known) ok = ok || entry.first == k;
    if (!ok) throw HttpError(400, "unknown parameter " + Quote(entry.first));
  }
}

Target ParseTarget(std::string_view target) {
  if (target.size() > kMaxTargetLength) {
    throw HttpError(414, "request target of " + std::to_string(target.size()) +
                             " bytes is longer than " + std::to_string(kMaxTargetLength));
  }
  if (target.empty() || target.front() != '/') {
    throw HttpError(400, "request target " + Quote(target) + " does not start with '/'");
  }
  for (char c : target) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (u < 0x21 || u == 0x7f) throw HttpError(400, "request target holds a control character");
  }
  Target out;
  const std::size_t q = target.find('?');
  std::string_view path = target.substr(0, q);
  std::string_view query = q == std::string_view::npos ? std::string_view() : target.substr(q + 1);
  const std::size_t hash = query.find('#');
  if (hash != std::string_view::npos) query = query.substr(0, hash);

  path.remove_prefix(1);
  while (!path.empty()) {
    const std::size_t slash = path.find('/');
    const std::string_view raw = path.substr(0, slash);
    if (raw.empty()) {
      // A trailing slash ("/metadata/") is tolerated; "//" inside is not.
      if (slash == std::string_view::npos) {
        out.trailing_slash = true;
        break;
      }
      throw HttpError(400, "request path holds an empty segment ('//')");
    }
    if (raw.find('%') != std::string_view::npos) out.escaped = true;
    std::optional<std::string> seg = PercentDecode(raw, false);
    if (!seg) throw HttpError(400, "request path segment " + Quote(raw) + " has a bad % escape");
    if (seg->find_first_of(std::string_view("/\\\0", 3)) != std::string::npos) {
      throw HttpError(400, "request path segment " + Quote(raw) +
                               " encodes a '/', '\\' or NUL character");
    }
    if (*seg == "." || *seg == "..") {
      throw HttpError(400, "request path holds a '" + *seg + "' segment");
    }
    out.segments.push_back(std::move(*seg));
    if (slash == std::string_view::npos) break;
    path.remove_prefix(slash + 1);
    if (path.empty()) {
      out.trailing_slash = true;
      break;
    }
  }

  while (!query.empty()) {
    const std::size_t amp = query.find('&');
    const std::string_view pair = query.substr(0, amp);
    if (!pair.empty()) {
      if (out.query.size() == kMaxQueryParameters) {
        throw HttpError(400, "more than " + std::to_string(kMaxQueryParameters) +
                                 " query parameters");
      }
      const std::size_t eq = pair.find('=');
      std::optional<std::string> name = PercentDecode(pair.substr(0, eq), true);
      std::optional<std::string> value = PercentDecode(
          eq == std::string_view::npos ? std::string_view() : pair.substr(eq + 1), true);
      if (!name || !value) {
        throw HttpError(400, "query parameter " + Quote(pair) + " has a bad % escape");
      }
      out.query.emplace_back(std::move(*name), std::move(*value));
    }
    if (amp == std::string_view::npos) break;
    query.remove_prefix(amp + 1);
  }
  return out;
}

double ParseNumber(std::string_view text, std::string_view what) {
  double value = 0;
  const char* first = text.data();
  const char* last = text.data() + text.size();
  if (!text.empty() && text.front() == '+') ++first;  // from_chars takes no '+'
  const auto [ptr, ec] = std::from_chars(first, last, value, std::chars_format::general);
  if (text.empty() || first == last || ec != std::errc() || ptr != last || !std::isfinite(value)) {
    throw HttpError(400, std::string(what) + " " + Quote(text) + " is not a finite number");
  }
  return value;
}

std::int64_t ParseInteger(std::string_view text, std::string_view what, std::int64_t lo,
                          std::int64_t hi) {
  std::int64_t value = 0;
  const std::size_t digits = text.size() - (!text.empty() && text.front() == '-' ? 1 : 0);
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || digits == 0 || digits > 10 || ec != std::errc() ||
      ptr != text.data() + text.size()) {
    throw HttpError(400, std::string(what) + " " + Quote(text) + " is not an integer");
  }
  if (value < lo || value > hi) {
    throw HttpError(400, std::string(what) + " " + std::to_string(value) + " is outside " +
                             std::to_string(lo) + ".." + std::to_string(hi));
  }
  return value;
}

std::int64_t ParseCanonicalIndex(std::string_view text, std::string_view what) {
  const bool digits = !text.empty() && text.size() <= 10 &&
                      text.find_first_not_of("0123456789") == std::string_view::npos;
  if (!digits || (text.size() > 1 && text.front() == '0')) {
    throw HttpError(400, std::string(what) + " " + Quote(text) +
                             " is not a tile coordinate as a canonical URL spells it "
                             "(decimal digits, no sign, no leading zero)");
  }
  std::int64_t value = 0;
  std::from_chars(text.data(), text.data() + text.size(), value);
  return value;
}

std::pair<double, double> ParseLatLon(std::string_view text, std::string_view what) {
  const std::size_t comma = text.find(',');
  if (comma == std::string_view::npos) {
    throw HttpError(400, std::string(what) + " " + Quote(text) + " is not 'lat,lon'");
  }
  const double lat = ParseNumber(text.substr(0, comma), std::string(what) + " latitude");
  const double lon = ParseNumber(text.substr(comma + 1), std::string(what) + " longitude");
  if (lat < -90 || lat > 90) {
    throw HttpError(400, std::string(what) + " latitude " + Quote(text.substr(0, comma)) +
                             " is outside [-90, 90]");
  }
  if (lon < -360 || lon > 360) {
    throw HttpError(400, std::string(what) + " longitude " + Quote(text.substr(comma + 1)) +
                             " is outside [-360, 360]");
  }
  return {lat, lon};
}

RangeRequest ParseRange(std::string_view header, std::uint64_t size) {
  RangeRequest out;
  header = Trim(header);
  constexpr std::string_view kUnit = "bytes=";
  if (header.substr(0, kUnit.size()) != kUnit) return out;
  std::string_view spec = Trim(header.substr(kUnit.size()));
  if (spec.find(',') != std::string_view::npos) return out;  // several ranges: send it all
  const std::size_t dash = spec.find('-');
  if (dash == std::string_view::npos) return out;
  const std::string_view a = Trim(spec.substr(0, dash)), b = Trim(spec.substr(dash + 1));
  auto parse = [](std::string_view s, std::uint64_t& v) {
    if (s.empty() || s.size() > 19) return false;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    return ec == std::errc() && ptr == s.data() + s.size();
  };
  std::uint64_t first = 0, last = 0;
  if (a.empty()) {  // suffix range: the last b bytes
    if (!parse(b, last)) return out;
    if (last == 0) {
      out.unsatisfiable = true;
      return out;
    }
    if (size == 0) {
      out.unsatisfiable = true;
      return out;
    }
    const std::uint64_t n = std::min(last, size);
    out.range = ByteRange{size - n, n};
    return out;
  }
  if (!parse(a, first)) return out;
  if (b.empty()) {
    last = size == 0 ? 0 : size - 1;
  } else if (!parse(b, last) || last < first) {
    return out;
  }
  if (first >= size) {
    out.unsatisfiable = true;
    return out;
  }
  last = std::min(last, size - 1);
  out.range = ByteRange{first, last - first + 1};
  return out;
}

bool IfNoneMatchMatches(std::string_view header, std::string_view etag) {
  header = Trim(header);
  if (header == "*") return true;
  // The opaque part of a tag, without W/ and quotes.
  auto opaque = [](std::string_view tag) {
    tag = Trim(tag);
    if (tag.substr(0, 2) == "W/") tag.remove_prefix(2);
    return tag;
  };
  const std::string_view mine = opaque(etag);
  while (!header.empty()) {
    const std::size_t comma = header.find(',');
    if (opaque(header.substr(0, comma)) == mine) return true;
    if (comma == std::string_view::npos) break;
    header.remove_prefix(comma + 1);
  }
  return false;
}

namespace {

bool EqualsNoCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const char x = a[i] >= 'A' && a[i] <= 'Z' ? static_cast<char>(a[i] + 32) : a[i];
    const char y = b[i] >= 'A' && b[i] <= 'Z' ? static_cast<char>(b[i] + 32) : b[i];
    if (x != y) return false;
  }
  return true;
}

// The comma-separated elements of all field lines, trimmed, empty ones
// left out (RFC 9110 section 5.6.1: "a, , b" is "a, b").
std::vector<std::string_view> ListElements(const std::vector<std::string_view>& lines) {
  std::vector<std::string_view> out;
  for (std::string_view line : lines) {
    while (true) {
      const std::size_t comma = line.find(',');
      const std::string_view e = Trim(line.substr(0, comma));
      if (!e.empty()) out.push_back(e);
      if (comma == std::string_view::npos) break;
      line.remove_prefix(comma + 1);
    }
  }
  return out;
}

// uri-host [ ":" port ] (RFC 3986 host: IP-literal, IPv4 or reg-name).
bool ValidHost(std::string_view host) {
  if (host.empty() || host.size() > 255) return false;
  std::string_view name = host, port;
  if (host.front() == '[') {
    const std::size_t close = host.find(']');
    if (close == std::string_view::npos) return false;
    const std::string_view inside = host.substr(1, close - 1);
    if (inside.empty() ||
        inside.find_first_not_of("0123456789abcdefABCDEF:.") != std::string_view::npos) {
      return false;
    }
    name = {};
    const std::string_view rest = host.substr(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') return false;
      port = rest.substr(1);
    }
  } else {
    const std::size_t colon = host.find(':');
    if (colon != std::string_view::npos) {
      name = host.substr(0, colon);
      port = host.substr(colon + 1);
      if (name.empty()) return false;
    }
    for (char c : name) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                      std::string_view("-._~!$&'()*+,;=%").find(c) != std::string_view::npos;
      if (!ok) return false;
    }
  }
  return port.size() <= 5 && port.find_first_not_of("0123456789") == std::string_view::npos;
}

}  // namespace

void CheckFraming(const RequestFraming& f) {
  if (!f.transfer_encoding.empty()) {
    if (f.version < 11) {
      throw HttpError(400, "Transfer-Encoding in an HTTP/1.0 request (RFC 9112 section 6.1)");
    }
    if (!f.content_length.empty()) {
      throw HttpError(400, "a request with both Transfer-Encoding and Content-Length");
    }
    const std::vector<std::string_view> codings = ListElements(f.transfer_encoding);
    if (codings.empty()) throw HttpError(400, "an empty Transfer-Encoding");
    std::size_t chunked = 0;
    for (std::string_view c : codings) chunked += EqualsNoCase(c, "chunked") ? 1 : 0;
    if (!EqualsNoCase(codings.back(), "chunked")) {
      throw HttpError(400, "the final transfer coding is " + Quote(codings.back()) +
                               ", not chunked: the body's length cannot be determined "
                               "(RFC 9112 section 6.3)");
    }
    if (chunked > 1) throw HttpError(400, "chunked is applied more than once (RFC 9112 section 7)");
    if (codings.size() > 1) {
      throw HttpError(501, "transfer coding " + Quote(codings.front()) +
                               " is not supported (only chunked)");
    }
  }
  if (!f.content_length.empty()) {
    const std::vector<std::string_view> lengths = ListElements(f.content_length);
    for (std::string_view l : lengths) {
      if (l.empty() || l.size() > 19 || l.find_first_not_of("0123456789") != std::string_view::npos ||
          l != lengths.front()) {
        throw HttpError(400, "Content-Length " + Quote(l) + " is not one decimal length");
      }
    }
    if (lengths.empty()) throw HttpError(400, "an empty Content-Length");
  }
  if (f.version >= 11 && f.host.size() != 1) {
    throw HttpError(400, f.host.empty() ? "an HTTP/1.1 request without Host (RFC 9112 section 3.2)"
                                        : "a request with more than one Host field");
  }
  if (f.host.size() > 1) throw HttpError(400, "a request with more than one Host field");
  if (f.host.size() == 1 && !ValidHost(Trim(f.host.front()))) {
    throw HttpError(400, "Host " + Quote(f.host.front()) + " is not a host[:port]");
  }
}

bool AcceptsGzip(std::string_view accept) {
  bool star = false, gzip = false, gzip_named = false;
  std::vector<std::string_view> lines{accept};
  for (std::string_view e : ListElements(lines)) {
    const std::size_t semi = e.find(';');
    const std::string_view coding = Trim(e.substr(0, semi));
    bool zero = false;
    if (semi != std::string_view::npos) {
      std::string_view params = Trim(e.substr(semi + 1));
      if (params.size() >= 2 && (params[0] == 'q' || params[0] == 'Q') && params[1] == '=') {
        const std::string_view q = Trim(params.substr(2));
        zero = !q.empty() && q.find_first_not_of("0.") == std::string_view::npos;
      }
    }
    if (EqualsNoCase(coding, "gzip") || EqualsNoCase(coding, "x-gzip")) {
      gzip_named = true;
      gzip = !zero;
    } else if (coding == "*") {
      star = !zero;
    }
  }
  return gzip || (!gzip_named && star);
}

std::string HttpDate(std::int64_t unix_seconds) {
  const std::time_t t = static_cast<std::time_t>(unix_seconds);
  std::tm tm{};
  gmtime_r(&t, &tm);
  // By hand: strftime's %a and %b follow the locale.
  static constexpr const char* kDays[] = {"Sun", "Mon", "Tue", "Wed", "Thu", "Fri", "Sat"};
  static constexpr const char* kMonths[] = {"Jan", "Feb", "Mar", "Apr", "May", "Jun",
                                            "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"};
  char text[40];
  std::snprintf(text, sizeof text, "%s, %02d %s %04d %02d:%02d:%02d GMT", kDays[tm.tm_wday % 7],
                tm.tm_mday, kMonths[tm.tm_mon % 12], tm.tm_year + 1900, tm.tm_hour, tm.tm_min,
                tm.tm_sec);
  return text;
}

}  // namespace planet::server
