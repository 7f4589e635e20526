// Writes TIFF files byte by byte (little-endian classic TIFF, one image
// directory), with any tag of any type and count, so that tests can make
// files that libtiff's writer refuses to produce: wrong tag types, absurd
// sizes, strips that point past the end of the file.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace planet::testing {

/// TIFF field types (TIFF 6.0, section 2).
enum class TiffType : std::uint16_t {
  kByte = 1,
  kAscii = 2,
  kShort = 3,
  kLong = 4,
  kRational = 5,
  kDouble = 12,
};

/// One directory entry: tag, type and the value bytes (little-endian,
/// `count` values of `type`).
struct RawTiffEntry {
  std::uint16_t tag = 0;
  TiffType type = TiffType::kShort;
  std::uint32_t count = 0;
  std::vector<std::uint8_t> value;
};

/// One TIFF image directory and its pixel data.
class RawTiff {
 public:
  RawTiff& Shorts(std::uint16_t tag, const std::vector<std::uint16_t>& v) {
    return Add(tag, TiffType::kShort, v.size(), v.data(), 2);
  }
  RawTiff& Longs(std::uint16_t tag, const std::vector<std::uint32_t>& v) {
    return Add(tag, TiffType::kLong, v.size(), v.data(), 4);
  }
  RawTiff& Doubles(std::uint16_t tag, const std::vector<double>& v) {
    return Add(tag, TiffType::kDouble, v.size(), v.data(), 8);
  }
  /// An ASCII tag: `text` and its terminating NUL.
  RawTiff& Ascii(std::uint16_t tag, const std::string& text) {
    return Add(tag, TiffType::kAscii, text.size() + 1, text.c_str(), 1);
  }
  /// Any type, count and value bytes (which need not agree).
  RawTiff& Add(std::uint16_t tag, TiffType type, std::size_t count, const void* value,
               std::size_t value_size) {
    RawTiffEntry e;
    e.tag = tag;
    e.type = type;
    e.count = static_cast<std::uint32_t>(count);
    const auto* p = static_cast<const std::uint8_t*>(value);
    e.value.assign(p, p + count * value_size);
    entries_.push_back(std::move(e));
    return *this;
  }
  /// The pixel data as one strip, placed last in the file; Bytes() adds
  /// StripOffsets and StripByteCounts (LONG) unless they were added.
  RawTiff& Strip(std::vector<std::uint8_t> bytes) {
    strip_ = std::move(bytes);
    return *this;
  }

  /// The file's bytes: header, directory, values, strip.
  std::vector<std::uint8_t> Bytes() const {
    std::vector<RawTiffEntry> entries = entries_;
    auto has = [&](std::uint16_t tag) {
      return std::any_of(entries.begin(), entries.end(),
                         [&](const RawTiffEntry& e) { return e.tag == tag; });
    };
    constexpr std::uint16_t kStripOffsets = 273, kStripByteCounts = 279;
    const bool auto_offset = !has(kStripOffsets);
    if (auto_offset) entries.push_back({kStripOffsets, TiffType::kLong, 1, {0, 0, 0, 0}});
    if (!has(kStripByteCounts)) {
      const auto n = static_cast<std::uint32_t>(strip_.size());
      entries.push_back({kStripByteCounts, TiffType::kLong, 1,
                         {std::uint8_t(n), std::uint8_t(n >> 8), std::uint8_t(n >> 16),
                          std::uint8_t(n >> 24)}});
    }
    std::stable_sort(entries.begin(), entries.end(),
                     [](const RawTiffEntry& a, const RawTiffEntry& b) { return a.tag < b.tag; });
    constexpr std::uint32_t kIfd = 8;
    const std::uint32_t values_at = kIfd + 2 + 12 * static_cast<std::uint32_t>(entries.size()) + 4;
    std::vector<std::uint8_t> values;
    for (const RawTiffEntry& e : entries) {
      if (e.value.size() > 4) {
        values.insert(values.end(), e.value.begin(), e.value.end());
        if (values.size() & 1) values.push_back(0);  // word alignment
      }
    }
    const std::uint32_t strip_at = values_at + static_cast<std::uint32_t>(values.size());
    std::vector<std::uint8_t> out = {'I', 'I', 42, 0};
    Put32(out, kIfd);
    Put16(out, static_cast<std::uint16_t>(entries.size()));
    std::uint32_t next_value = values_at;
    for (RawTiffEntry e : entries) {
      if (e.tag == kStripOffsets && auto_offset) {
        e.value = {std::uint8_t(strip_at), std::uint8_t(strip_at >> 8),
                   std::uint8_t(strip_at >> 16), std::uint8_t(strip_at >> 24)};
      }
      Put16(out, e.tag);
      Put16(out, static_cast<std::uint16_t>(e.type));
      Put32(out, e.count);
      if (e.value.size() <= 4) {
        e.value.resize(4, 0);
        out.insert(out.end(), e.value.begin(), e.value.end());
      } else {
        Put32(out, next_value);
        next_value += static_cast<std::uint32_t>(e.value.size() + (e.value.size() & 1));
      }
    }
    Put32(out, 0);  // no next directory
    out.insert(out.end(), values.begin(), values.end());
    out.insert(out.end(), strip_.begin(), strip_.end());
    return out;
  }

 private:
  static void Put16(std::vector<std::uint8_t>& out, std::uint16_t v) {
    out.push_back(static_cast<std::uint8_t>(v));
    out.push_back(static_cast<std::uint8_t>(v >> 8));
  }
  static void Put32(std::vector<std::uint8_t>& out, std::uint32_t v) {
    for (int s = 0; s < 32; s += 8) out.push_back(static_cast<std::uint8_t>(v >> s));
  }
  std::vector<RawTiffEntry> entries_;
  std::vector<std::uint8_t> strip_;
};

}  // namespace planet::testing
