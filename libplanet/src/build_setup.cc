// What a build derives from its input (a RasterMosaic: one raster is a
// mosaic of one) and options before any tile is made: the tile format, the
// maximum level, the tiles, and the manifest with its build record.
#include <algorithm>
#include <filesystem>
#include <limits>

#include "build_record.h"
#include "pyramid_build.h"

namespace planet::detail {

BuildSetup PrepareBuild(const RasterMosaic& mosaic, const Body& body, const Mapping& mapping,
                        const PyramidBuildOptions& o) {
  const RasterSpec& spec = mosaic.info(0).spec;
  if (!o.imagery && spec.channels != 1) {
    throw InputError("'" + spec.path + "' has " + std::to_string(spec.channels) +
                     " channels; elevation needs one (use PyramidBuildOptions::imagery for colour)");
  }
  if (o.imagery && !spec.imagery) {
    throw InputError("'" + spec.path + "' is not 8-bit imagery");
  }
  BuildSetup setup;
  setup.mosaic = &mosaic;
  setup.format = o.tile_format();
  const int n = setup.format.layout.tile_size;
  setup.channels = o.imagery ? spec.channels : 1;
  setup.alpha = o.imagery && spec.has_alpha();
  setup.chosen_level = !o.max_level;
  const int max_level =
      o.max_level ? *o.max_level : ChooseMaxLevel(mosaic.info(mosaic.finest()).spec.geo, mapping, n);
  setup.max_level = max_level;
  setup.index = std::make_shared<const MosaicTileIndex>(mosaic, body, mapping, max_level);
  setup.tiles = setup.index->AllTiles();

  PyramidManifest& m = setup.manifest;
  m.body = body.ToString();
  m.mapping = mapping.info().name;
  if (mapping.info().has_param) m.mapping_param = mapping.param();
  m.format = setup.format;
  m.min_level = 0;
  m.max_level = max_level;
  m.kind = o.imagery ? "imagery" : "elevation";
  m.srgb = o.imagery && spec.srgb;
  m.value_min = m.value_max = std::numeric_limits<double>::quiet_NaN();
  for (int l = 0; l <= max_level; ++l) m.levels.push_back({l, setup.tiles[l].size()});

  // Every input, and the coverage: the inputs' bounding box (informational:
  // a reader lists the tiles from `inputs`), or the first global input's.
  BuildRecord record;
  m.global = false;
  m.west = m.south = std::numeric_limits<double>::infinity();
  m.east = m.north = -m.west;
  for (std::size_t i = 0; i < mosaic.size(); ++i) {
    const MosaicInputInfo& info = mosaic.info(i);
    ManifestInput in;
    in.path = info.input.path;
    in.order = static_cast<int>(i) + 1;
    in.crc32 = FileCrc32(in.path, &in.size);
    in.vertical = VerticalDatumName(info.input.vertical);
    in.global = info.global;
    in.west = info.extent.west;
    in.south = info.extent.south;
    in.east = info.extent.east;
    in.north = info.extent.north;
    m.global = m.global || info.global;
    m.west = std::min(m.west, in.west);
    m.south = std::min(m.south, in.south);
    m.east = std::max(m.east, in.east);
    m.north = std::max(m.north, in.north);
    record.inputs.push_back({in.crc32, in.size, in.vertical});
    m.inputs.push_back(std::move(in));
  }
  if (m.global) {
    const auto g = std::find_if(m.inputs.begin(), m.inputs.end(),
                                [](const ManifestInput& in) { return in.global; });
    m.west = g->west;
    m.south = g->south;
    m.east = g->east;
    m.north = g->north;
  } else if (m.east - m.west > 360) {
    m.east = m.west + 360;
  }
  m.input_name = std::filesystem::path(m.inputs.front().path).filename().string();
  m.input_size = m.inputs.front().size;
  m.input_crc32 = m.inputs.front().crc32;
  m.vertical = mosaic.imagery() ? "unspecified" : VerticalDatumName(mosaic.options().output_vertical);
  if (const GeoidGrid* g = mosaic.geoid()) {
    m.geoid_path = mosaic.options().geoid_path;
    m.geoid_crc32 = FileCrc32(g->path(), &m.geoid_size);
  }

  record.store = o.store;
  record.filter = o.resample.filter;
  record.max_supersample = o.resample.max_supersample;
  record.max_coordinate_error = o.resample.max_coordinate_error;
  record.linear_light = m.srgb;
  record.input_crc32 = m.input_crc32;
  record.input_size = m.input_size;
  record.body = m.body;
  record.mapping = mapping.ToString();
  record.format = setup.format;
  record.max_level = max_level;
  record.max_level_chosen = setup.chosen_level;
  record.priority = mosaic.options().priority;
  record.output_vertical = m.vertical;
  record.geoid_crc32 = m.geoid_crc32;
  record.extent = mosaic.options().raster.extent;
  m.build_options = record.ToJson();
  return setup;
}

}  // namespace planet::detail
