#include "tile_index.h"

#include <algorithm>
#include <charconv>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <limits>

namespace planet::detail {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// The tab-separated fields of one line.
std::vector<std::string_view> Fields(std::string_view line) {
  std::vector<std::string_view> f;
  std::size_t start = 0;
  for (;;) {
    const std::size_t tab = line.find('\t', start);
    f.push_back(line.substr(start, tab == line.npos ? line.npos : tab - start));
    if (tab == line.npos) return f;
    start = tab + 1;
  }
}

bool ParseFloat(std::string_view s, float& out) {
  if (s == "nan") {
    out = kNaN;
    return true;
  }
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && end == s.data() + s.size() && !std::isinf(out);
}

template <class Int>
bool ParseUnsigned(std::string_view s, Int& out, int base) {
  if (s.empty() || s.size() > 20) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out, base);
  return ec == std::errc() && end == s.data() + s.size();
}

template <class F>
void ForEachLine(std::string_view text, const std::string& what, F&& f) {
  std::size_t start = 0, number = 0;
  while (start < text.size()) {
    const std::size_t nl = text.find('\n', start);
    const std::string_view line = text.substr(start, nl == text.npos ? text.npos : nl - start);
    ++number;
    if (!f(line)) {
      throw InputError(what + ": malformed line " + std::to_string(number) + " '" +
                       std::string(line.substr(0, 80)) + "'");
    }
    if (nl == text.npos) break;
    start = nl + 1;
  }
}

void SortUnique(std::vector<TileIndexEntry>& entries, const std::string& what) {
  std::sort(entries.begin(), entries.end(),
            [](const TileIndexEntry& a, const TileIndexEntry& b) { return a.id < b.id; });
  for (std::size_t k = 1; k < entries.size(); ++k) {
    if (entries[k].id == entries[k - 1].id) {
      throw InputError(what + ": tile " + TileKey::FromId(entries[k].id).ToString() +
                       " is listed twice");
    }
  }
}

}  // namespace

const TileIndexEntry* TileIndex::Find(std::uint64_t id) const {
  const auto it = std::lower_bound(
      entries_.begin(), entries_.end(), id,
      [](const TileIndexEntry& e, std::uint64_t v) { return e.id < v; });
  return it != entries_.end() && it->id == id ? &*it : nullptr;
}

std::vector<std::uint64_t> TileIndex::Ids(int level) const {
  std::vector<std::uint64_t> ids;
  for (const TileIndexEntry& e : entries_) {
    if (TileKey::FromId(e.id).level() == level) ids.push_back(e.id);
  }
  return ids;  // ascending: entries_ are sorted by id
}

TileIndex TileIndex::ParseChecked(std::string_view text, const PyramidManifest& manifest,
                                  const std::string& what) {
  TileIndex index;
  index.checked_ = true;
  const std::uint64_t max_bytes = MaxTileBytes(manifest.format);
  ForEachLine(text, what, [&](std::string_view line) {
    const auto f = Fields(line);
    if (f.size() != 5) return false;
    TileIndexEntry e;
    try {
      const TileKey key = TileKey::Parse(std::string(f[0]));
      if (key.level() < manifest.min_level || key.level() > manifest.max_level) return false;
      e.id = key.id();
    } catch (const std::invalid_argument&) {
      return false;
    }
    if (!ParseUnsigned(f[1], e.size, 10) || e.size > max_bytes) return false;
    if (f[2].size() != 8 || !ParseUnsigned(f[2], e.crc32, 16)) return false;
    if (!ParseFloat(f[3], e.range.min) || !ParseFloat(f[4], e.range.max)) return false;
    index.entries_.push_back(e);
    return true;
  });
  SortUnique(index.entries_, what);
  return index;
}

TileIndex TileIndex::ParseRanges(std::string_view text, const std::string& what) {
  TileIndex index;
  ForEachLine(text, what, [&](std::string_view line) {
    const auto f = Fields(line);
    if (f.size() != 3) return false;
    TileIndexEntry e;
    try {
      e.id = TileKey::Parse(std::string(f[0])).id();
    } catch (const std::invalid_argument&) {
      return false;
    }
    return ParseFloat(f[1], e.range.min) && ParseFloat(f[2], e.range.max) &&
           (index.entries_.push_back(e), true);
  });
  SortUnique(index.entries_, what);
  return index;
}

std::string TileIndex::Format(std::vector<TileIndexEntry> entries) {
  std::sort(entries.begin(), entries.end(),
            [](const TileIndexEntry& a, const TileIndexEntry& b) { return a.id < b.id; });
  std::string text;
  text.reserve(entries.size() * 48);
  char buf[160];
  for (const TileIndexEntry& e : entries) {
    // Any NaN (also one with its sign bit set) is written "nan".
    const double lo = std::isnan(e.range.min) ? double(kNaN) : double(e.range.min);
    const double hi = std::isnan(e.range.max) ? double(kNaN) : double(e.range.max);
    std::snprintf(buf, sizeof buf, "%s\t%" PRIu64 "\t%08" PRIx32 "\t%.9g\t%.9g\n",
                  TileKey::FromId(e.id).ToString().c_str(), e.size, e.crc32, lo, hi);
    text += buf;
  }
  return text;
}

}  // namespace planet::detail
