// planet-tile info: a summary of a pyramid's manifest and contents.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "cli_util.h"
#include "planet/store.h"

namespace planet::cli {
namespace {

struct InfoOptions {
  std::string pyramid;
  bool json = false;
};

int RunInfo(const InfoOptions& o) {
  const std::unique_ptr<TileStore> store = TileStore::Open(o.pyramid);
  const PyramidManifest& m = store->manifest();
  if (o.json) {
    std::fwrite(m.ToJson().data(), 1, m.ToJson().size(), stdout);
    return 0;
  }
  const TileFormat& f = m.format;
  std::printf("pyramid   %s (%s, format version %d)\n", o.pyramid.c_str(),
              StoreFormatName(store->format()), m.format_version);
  std::printf("body      %s\n", m.body.c_str());
  std::printf("mapping   %s\n", m.GetMapping().ToString().c_str());
  std::printf("kind      %s, %s tiles encoded as %s%s\n", m.kind.c_str(),
              TileDataTypeName(f.type), TileEncodingName(f.encoding),
              f.type == TileDataType::kInt16
                  ? (" (value = code * " + FormatDouble17(f.scale) + " + " +
                     FormatDouble17(f.offset) + ")")
                        .c_str()
                  : "");
  std::printf("tiles     %d x %d interior pixels, border %d (stored %d x %d)\n",
              f.layout.tile_size, f.layout.tile_size, f.layout.border, f.stored_size(),
              f.stored_size());
  std::printf("levels    %d..%d\n", m.min_level, m.max_level);
  for (const LevelInfo& l : m.levels) {
    std::printf("  level %2d: %llu tiles\n", l.level, static_cast<unsigned long long>(l.tiles));
  }
  std::printf("total     %llu tiles\n", static_cast<unsigned long long>(m.total_tiles()));
  if (m.kind == "elevation") {
    std::printf("values    %.9g .. %.9g\n", m.value_min, m.value_max);
  } else {
    std::printf("colour    %s\n", m.srgb ? "sRGB" : "linear codes");
  }
  std::printf("coverage  %s (W %.9g, S %.9g, E %.9g, N %.9g)\n",
              m.global ? "global" : "regional", m.west, m.south, m.east, m.north);
  if (m.inputs.empty()) {
    std::printf("input     %s (%llu bytes, crc32 %s)\n", m.input_name.c_str(),
                static_cast<unsigned long long>(m.input_size), m.input_crc32.c_str());
  } else {
    std::printf("inputs    %zu, in the order applied:\n", m.inputs.size());
    for (const ManifestInput& in : m.inputs) {
      std::printf("  %3d  %s (%llu bytes, crc32 %s%s%s)\n", in.order, in.path.c_str(),
                  static_cast<unsigned long long>(in.size), in.crc32.c_str(),
                  in.vertical == "unspecified" ? "" : ", vertical ", 
                  in.vertical == "unspecified" ? "" : in.vertical.c_str());
    }
    if (m.kind == "elevation") {
      std::printf("vertical  %s%s%s\n", m.vertical.c_str(),
                  m.geoid_path.empty() ? "" : ", converted with geoid ", m.geoid_path.c_str());
    }
  }
  std::error_code ec;
  std::uintmax_t bytes = 0;
  if (std::filesystem::is_directory(o.pyramid)) {
    for (const auto& e : std::filesystem::recursive_directory_iterator(o.pyramid)) {
      if (e.is_regular_file()) bytes += e.file_size();
    }
  } else {
    bytes = std::filesystem::file_size(o.pyramid, ec);
  }
  std::printf("size      %.1f MiB\n", static_cast<double>(bytes) / (1 << 20));
  return 0;
}

}  // namespace

void AddInfoCommand(CLI::App& app, Runner& run) {
  auto o = std::make_shared<InfoOptions>();
  CLI::App* cmd = app.add_subcommand("info", "Print a summary of a pyramid");
  cmd->add_option("pyramid", o->pyramid, "Pyramid directory or archive")->required();
  cmd->add_flag("--json", o->json, "Print the manifest (JSON)");
  cmd->callback([&run, o] { run = [o] { return RunInfo(*o); }; });
}

}  // namespace planet::cli
