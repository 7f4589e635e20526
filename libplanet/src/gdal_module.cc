// planet_gdal.so: the only code that touches GDAL (see gdal_module.h).
#include <gdal.h>
#include <ogr_srs_api.h>
#include <cpl_conv.h>
#include <cpl_error.h>
#include <cpl_string.h>
#include <cpl_minixml.h>
#include <cpl_vsi.h>

#include <cmath>
#include <memory>
#include <mutex>
#include <string>

#include "gdal_module.h"

namespace planet::detail {

struct GdalReader {
  GDALDatasetH dataset = nullptr;
  GDALDataType type = GDT_Float32;
  int bands = 0;
  int sample_bytes = 4;
};

namespace {

// GDAL's last error message on this thread, or `otherwise`.
std::string LastError(const char* otherwise) {
  const char* m = CPLGetLastErrorMsg();
  return m && *m ? std::string(m) : std::string(otherwise);
}

// Errors are read with CPLGetLastErrorMsg, not printed.
void CPL_STDCALL Quiet(CPLErr, CPLErrorNum, const char*) {}

void Init() {
  static std::once_flag once;
  std::call_once(once, [] {
    GDALAllRegister();
    GDALSetCacheMax64(static_cast<GIntBig>(kGdalCacheBytes));
  });
}

// The first source file a VRT names (SourceFilename, relative to the VRT
// where relativeToVRT says so) that is not there, searched from `node` on.
std::string MissingVrtSource(const CPLXMLNode* node, const std::string& vrt_dir) {
  for (; node; node = node->psNext) {
    if (node->eType != CXT_Element) continue;
    if (EQUAL(node->pszValue, "SourceFilename")) {
      const char* name = CPLGetXMLValue(node, nullptr, "");
      const bool relative = CPLTestBool(CPLGetXMLValue(node, "relativeToVRT", "0"));
      const std::string file = relative ? CPLFormFilename(vrt_dir.c_str(), name, nullptr) : name;
      VSIStatBufL st;
      if (!file.empty() && VSIStatL(file.c_str(), &st) != 0) return file;
    }
    const std::string below = MissingVrtSource(node->psChild, vrt_dir);
    if (!below.empty()) return below;
  }
  return "";
}

// Fills the CRS fields of `info` from `ds`.
void DescribeCrs(GDALDatasetH ds, GdalRasterInfo* info) {
  OGRSpatialReferenceH srs = GDALGetSpatialRef(ds);
  if (!srs) return;
  const char* name = OSRGetName(srs);
  const char* code = OSRGetAuthorityCode(srs, nullptr);
  const char* authority = OSRGetAuthorityName(srs, nullptr);
  info->crs_name = authority && code ? std::string(authority) + ":" + code
                                     : name ? std::string(name) : std::string("unnamed");
  if (OSRIsGeographic(srs) && !OSRIsDerivedGeographic(srs)) {
    info->crs = GdalRasterInfo::Crs::kGeographic;
    // Units of the angles, in degrees (1 for degrees, 180/pi for radians).
    const double radians = OSRGetAngularUnits(srs, nullptr);
    info->angular_units = radians > 0 ? radians * 180.0 / M_PI : 1.0;
    OGRErr e = OGRERR_NONE;
    info->semi_major = OSRGetSemiMajor(srs, &e);
    if (e != OGRERR_NONE) info->semi_major = 0;
    info->semi_minor = OSRGetSemiMinor(srs, &e);
    if (e != OGRERR_NONE) info->semi_minor = 0;
  } else {
    info->crs = GdalRasterInfo::Crs::kOther;
    if (name && info->crs_name != name) info->crs_name += std::string(" (") + name + ")";
  }
}

GdalReader* Open(const char* path, GdalRasterInfo* info, std::string* why) {
  Init();
  CPLPushErrorHandler(Quiet);
  CPLErrorReset();
  GDALDatasetH ds = GDALOpenEx(path, GDAL_OF_RASTER | GDAL_OF_READONLY, nullptr, nullptr, nullptr);
  if (!ds) {
    *why = LastError("not a raster GDAL reads");
    GDALDriverH claims = GDALIdentifyDriverEx(path, GDAL_OF_RASTER, nullptr, nullptr);
    info->driver = claims ? GDALGetDriverShortName(claims) : "";
    CPLPopErrorHandler();
    return nullptr;
  }
  auto r = std::make_unique<GdalReader>();
  r->dataset = ds;
  GDALDriverH driver = GDALGetDatasetDriver(ds);
  info->driver = driver ? GDALGetDriverShortName(driver) : "";
  info->width = GDALGetRasterXSize(ds);
  info->height = GDALGetRasterYSize(ds);
  info->bands = GDALGetRasterCount(ds);
  if (info->bands < 1) {
    *why = "no raster bands";
    GDALClose(ds);
    r->dataset = nullptr;
    CPLPopErrorHandler();
    return nullptr;
  }
  GDALRasterBandH band = GDALGetRasterBand(ds, 1);
  const GDALDataType t = GDALGetRasterDataType(band);
  info->file_type = GDALGetDataTypeName(t);
  switch (t) {
    case GDT_Byte: info->type = GdalType::kUInt8; r->type = GDT_Byte; break;
    case GDT_UInt16: info->type = GdalType::kUInt16; r->type = GDT_UInt16; break;
    case GDT_Int16: info->type = GdalType::kInt16; r->type = GDT_Int16; break;
    case GDT_Float32: info->type = GdalType::kFloat32; r->type = GDT_Float32; break;
    default:  // Int8, (U)Int32, (U)Int64, Float64, complex: as float32
      info->type = GdalType::kFloat32;
      r->type = GDT_Float32;
      info->lossy = true;
      break;
  }
  r->bands = info->bands;
  r->sample_bytes = GDALGetDataTypeSizeBytes(r->type);
  double gt[6];
  info->has_transform = GDALGetGeoTransform(ds, gt) == CE_None;
  if (info->has_transform) {
    for (int i = 0; i < 6; ++i) info->transform[i] = gt[i];
  }
  DescribeCrs(ds, info);
  int has_nodata = 0;
  const double nodata = GDALGetRasterNoDataValue(band, &has_nodata);
  info->has_nodata = has_nodata != 0;
  info->nodata = nodata;
  int has = 0;
  const double scale = GDALGetRasterScale(band, &has);
  info->scale = has ? scale : 1;
  const double offset = GDALGetRasterOffset(band, &has);
  info->offset = has ? offset : 0;
  GDALGetBlockSize(band, &info->block_width, &info->block_height);
  // A VRT's sources must all be there (GDAL would read a missing one as
  // an error only when a block needs it).
  if (info->driver == "VRT") {
    char** xml = GDALGetMetadata(ds, "xml:VRT");
    if (xml && xml[0]) {
      if (CPLXMLNode* root = CPLParseXMLString(xml[0])) {
        info->missing_file = MissingVrtSource(root, CPLGetPath(path));
        CPLDestroyXMLNode(root);
      }
    }
  }
  CPLPopErrorHandler();
  return r.release();
}

bool Read(GdalReader* r, int x0, int y0, int w, int h, void* out, std::size_t row_bytes,
          std::string* why) {
  CPLPushErrorHandler(Quiet);
  CPLErrorReset();
  const GSpacing pixel = static_cast<GSpacing>(r->sample_bytes) * r->bands;
  const CPLErr e = GDALDatasetRasterIOEx(r->dataset, GF_Read, x0, y0, w, h, out, w, h, r->type,
                                         r->bands, nullptr, pixel, static_cast<GSpacing>(row_bytes),
                                         r->sample_bytes, nullptr);
  // A source that fails to open is a warning in some drivers (VRT): any
  // error counts.
  const bool ok = e == CE_None && CPLGetLastErrorType() < CE_Failure;
  if (!ok) *why = LastError("read failed");
  CPLPopErrorHandler();
  return ok;
}

void Close(GdalReader* r) {
  if (!r) return;
  if (r->dataset) GDALClose(r->dataset);
  delete r;
}

const GdalApi kApi{kGdalAbi, Open, Read, Close};

}  // namespace
}  // namespace planet::detail

extern "C" __attribute__((visibility("default"))) const planet::detail::GdalApi* planet_gdal_api() {
  return &planet::detail::kApi;
}
