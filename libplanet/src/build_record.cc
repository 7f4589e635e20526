// The record of a build (build_record.h): its one JSON writer and reader.
#include "build_record.h"

#include <nlohmann/json.hpp>

#include "planet/vertical.h"

namespace planet::detail {
namespace {

std::optional<StoreFormat> ParseStore(const std::string& name) {
  if (name == StoreFormatName(StoreFormat::kDirectory)) return StoreFormat::kDirectory;
  if (name == StoreFormatName(StoreFormat::kArchive)) return StoreFormat::kArchive;
  return std::nullopt;
}

// The value of `key` in `j` parsed by `parse`, or `fallback` when absent.
template <typename T, typename Parse>
T Named(const nlohmann::json& j, const char* key, T fallback, Parse parse) {
  if (!j.contains(key)) return fallback;
  const auto v = parse(j.at(key).get<std::string>());
  if (!v) throw std::invalid_argument(std::string("unknown ") + key + " '" + j.at(key).get<std::string>() + "'");
  return *v;
}

}  // namespace

std::string BuildRecord::ToJson() const {
  nlohmann::ordered_json j;
  j["store"] = StoreFormatName(store);
  j["filter"] = ResampleFilterName(filter);
  j["max_supersample"] = max_supersample;
  j["max_coordinate_error"] = max_coordinate_error;
  j["linear_light"] = linear_light;
  j["input_crc32"] = input_crc32;
  j["input_size"] = input_size;
  j["body"] = body;
  j["mapping"] = mapping;
  j["tile_size"] = format.layout.tile_size;
  j["border"] = format.layout.border;
  j["max_level"] = max_level;
  j["data_type"] = TileDataTypeName(format.type);
  j["encoding"] = TileEncodingName(format.encoding);
  j["scale"] = format.scale;
  j["offset"] = format.offset;
  j["max_level_chosen"] = max_level_chosen;
  j["priority"] = MosaicPriorityName(priority);
  j["output_vertical"] = output_vertical;
  j["geoid_crc32"] = geoid_crc32;
  nlohmann::ordered_json in = nlohmann::ordered_json::array();
  for (const Input& i : inputs) {
    in.push_back({{"crc32", i.crc32}, {"size", i.size}, {"vertical", i.vertical}});
  }
  j["inputs"] = in;
  if (extent) j["extent"] = {extent->west, extent->south, extent->east, extent->north};
  return j.dump();
}

BuildRecord BuildRecord::Parse(const std::string& text, const std::string& what) {
  BuildRecord r;
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    if (!j.is_object()) throw std::invalid_argument("not an object");
    r.store = Named(j, "store", r.store, ParseStore);
    r.filter = Named(j, "filter", r.filter, [](const std::string& s) { return ParseResampleFilter(s); });
    r.max_supersample = j.value("max_supersample", r.max_supersample);
    r.max_coordinate_error = j.value("max_coordinate_error", r.max_coordinate_error);
    r.linear_light = j.value("linear_light", r.linear_light);
    r.input_crc32 = j.value("input_crc32", r.input_crc32);
    r.input_size = j.value("input_size", r.input_size);
    r.body = j.value("body", r.body);
    r.mapping = j.value("mapping", r.mapping);
    r.format.layout.tile_size = j.value("tile_size", r.format.layout.tile_size);
    r.format.layout.border = j.value("border", r.format.layout.border);
    r.max_level = j.value("max_level", r.max_level);
    r.format.type = Named(j, "data_type", r.format.type, [](const std::string& s) { return ParseTileDataType(s); });
    r.format.encoding =
        Named(j, "encoding", r.format.encoding, [](const std::string& s) { return ParseTileEncoding(s); });
    r.format.scale = j.value("scale", r.format.scale);
    r.format.offset = j.value("offset", r.format.offset);
    r.max_level_chosen = j.value("max_level_chosen", r.max_level_chosen);
    r.priority = Named(j, "priority", r.priority, [](const std::string& s) { return ParseMosaicPriority(s); });
    r.output_vertical = j.value("output_vertical", r.output_vertical);
    r.geoid_crc32 = j.value("geoid_crc32", r.geoid_crc32);
    if (j.contains("inputs")) {
      for (const auto& i : j.at("inputs")) {
        r.inputs.push_back({i.at("crc32").get<std::string>(), i.at("size").get<std::uint64_t>(),
                            i.value("vertical", std::string("unspecified"))});
      }
    }
    if (j.contains("extent")) {
      const auto& e = j.at("extent");
      r.extent = Extent{e.at(0).get<double>(), e.at(1).get<double>(), e.at(2).get<double>(),
                        e.at(3).get<double>()};
    }
  } catch (const std::exception& e) {
    throw InputError("the build record of '" + what + "' (manifest \"build\") is not readable: " +
                     e.what());
  }
  return r;
}

PyramidBuildOptions BuildRecord::build_options() const {
  PyramidBuildOptions o;
  o.store = store;
  o.layout = format.layout;
  if (!max_level_chosen) o.max_level = max_level;
  o.imagery = format.type == TileDataType::kRgba8;
  o.elevation_type = o.imagery ? TileDataType::kFloat32 : format.type;
  o.encoding = format.encoding;
  o.scale = format.scale;
  o.offset = format.offset;
  o.resample.filter = filter;
  o.resample.max_supersample = max_supersample;
  o.resample.max_coordinate_error = max_coordinate_error;
  return o;
}

MosaicOptions BuildRecord::mosaic_options(bool imagery) const {
  MosaicOptions mo;
  mo.raster.imagery = imagery;
  mo.raster.linear_light = linear_light;
  mo.raster.extent = extent;
  mo.priority = priority;
  mo.output_vertical = ParseVerticalDatum(output_vertical).value_or(VerticalDatum::kUnspecified);
  return mo;
}

bool SameBuild(const std::string& a, const std::string& b) {
  try {
    return nlohmann::json::parse(a) == nlohmann::json::parse(b);
  } catch (const nlohmann::json::exception&) {
    return false;
  }
}

}  // namespace planet::detail
