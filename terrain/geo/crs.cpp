// CRS parsing and horizontal transforms to WGS 84 through GDAL/PROJ (see crs.h).
#include "terrain/geo/crs.h"

#include "terrain/geo/ogr_util.h"

#include <algorithm>
#include <cmath>

namespace terrain {

struct Crs::Impl {
    OGRSpatialReference srs;
};

namespace {

using geo_detail::QuietGdalErrors;

std::string authority_of(const OGRSpatialReference& srs, const char* key) {
    const char* name = srs.GetAuthorityName(key);
    const char* code = srs.GetAuthorityCode(key);
    if (name && code) return std::string(name) + ":" + code;
    return {};
}

OGRSpatialReference horizontal_part(const OGRSpatialReference& srs) {
    OGRSpatialReference h(srs);
    if (h.IsCompound()) h.StripVertical();
    h.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    return h;
}

}  // namespace

Crs::Crs() : impl_(std::make_unique<Impl>()) {}
Crs::~Crs() = default;
Crs::Crs(const Crs& o) : impl_(std::make_unique<Impl>(*o.impl_)) {}
Crs& Crs::operator=(const Crs& o) {
    if (this != &o) impl_ = std::make_unique<Impl>(*o.impl_);
    return *this;
}
Crs::Crs(Crs&&) noexcept = default;
Crs& Crs::operator=(Crs&&) noexcept = default;

Crs Crs::parse(const std::string& text) {
    if (text.empty()) throw CrsError("empty CRS");
    Crs crs;
    QuietGdalErrors quiet;
    // The limitations refuse URLs and file names: a CRS string must never make us read a file.
    const OGRErr err = crs.impl_->srs.SetFromUserInput(text.c_str(),
                                                       OGRSpatialReference::SET_FROM_USER_INPUT_LIMITATIONS);
    if (err != OGRERR_NONE || crs.impl_->srs.IsEmpty()) {
        const std::string detail = quiet.last();
        throw CrsError("unknown CRS '" + text + "'" + (detail.empty() ? "" : " (" + detail + ")"));
    }
    if (!crs.impl_->srs.IsGeographic() && !crs.impl_->srs.IsProjected())
        throw CrsError("CRS '" + text + "' has no horizontal part (geographic or projected)");
    crs.impl_->srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    return crs;
}

bool Crs::valid() const { return !impl_->srs.IsEmpty(); }
bool Crs::is_geographic() const { return impl_->srs.IsGeographic(); }
bool Crs::is_compound() const { return impl_->srs.IsCompound(); }

std::string Crs::name() const {
    if (!valid()) return {};
    OGRSpatialReference h = horizontal_part(impl_->srs);
    std::string code = authority_of(h, nullptr);
    if (code.empty()) {
        // WKT without an ID (common in LAS and .prj files): let GDAL recognise well-known systems.
        QuietGdalErrors quiet;
        if (h.AutoIdentifyEPSG() == OGRERR_NONE) code = authority_of(h, nullptr);
    }
    if (!code.empty()) return code;
    const char* n = h.GetName();
    return n ? n : "unnamed CRS";
}

std::string Crs::vertical_code() const {
    if (!valid() || !impl_->srs.IsCompound()) return {};
    return authority_of(impl_->srs, "VERT_CS");
}

std::string Crs::wkt() const {
    if (!valid()) return {};
    const char* opts[] = {"FORMAT=WKT2_2019", nullptr};
    std::string out;
    char* s = nullptr;
    QuietGdalErrors quiet;
    if (impl_->srs.exportToWkt(&s, opts) == OGRERR_NONE && s) out = s;
    CPLFree(s);
    return out;
}

struct ToWgs84::Impl {
    std::unique_ptr<OGRCoordinateTransformation> ct;
    std::string source_name;
};

ToWgs84::ToWgs84(const Crs& source) : impl_(std::make_unique<Impl>()) {
    if (!source.valid()) throw CrsError("no source CRS for the transform to WGS 84");
    OGRSpatialReference src = horizontal_part(source.impl().srs);
    OGRSpatialReference dst;
    dst.importFromEPSG(4326);
    dst.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    impl_->source_name = source.name();
    QuietGdalErrors quiet;
    impl_->ct.reset(OGRCreateCoordinateTransformation(&src, &dst));
    if (!impl_->ct)
        throw CrsError("cannot transform from " + impl_->source_name + " to WGS 84: " + quiet.last());
}
ToWgs84::~ToWgs84() = default;
ToWgs84::ToWgs84(ToWgs84&&) noexcept = default;
ToWgs84& ToWgs84::operator=(ToWgs84&&) noexcept = default;

void ToWgs84::apply(std::vector<Vec3>& points) const {
    QuietGdalErrors quiet;
    const size_t bad = geo_detail::transform_in_place(*impl_->ct, points, false);
    if (bad < points.size())
        throw CrsError("point " + std::to_string(bad) + " (" + std::to_string(points[bad].x) + ", " +
                       std::to_string(points[bad].y) + ") cannot be transformed from " + impl_->source_name +
                       " to WGS 84");
}

Vec3 ToWgs84::apply(Vec3 p) const {
    std::vector<Vec3> one{p};
    apply(one);
    return one[0];
}

namespace geo_detail {

size_t transform_in_place(OGRCoordinateTransformation& ct, std::vector<Vec3>& points, bool with_z) {
    constexpr size_t kChunk = 1 << 16;
    std::vector<double> xs, ys, zs;
    std::vector<int> ok;
    for (size_t start = 0; start < points.size(); start += kChunk) {
        const size_t n = std::min(kChunk, points.size() - start);
        xs.resize(n);
        ys.resize(n);
        zs.resize(n);
        ok.assign(n, 0);
        for (size_t i = 0; i < n; ++i) {
            xs[i] = points[start + i].x;
            ys[i] = points[start + i].y;
            zs[i] = points[start + i].z;
        }
        ct.Transform(static_cast<int>(n), xs.data(), ys.data(), with_z ? zs.data() : nullptr, ok.data());
        for (size_t i = 0; i < n; ++i) {
            if (!ok[i] || !std::isfinite(xs[i]) || !std::isfinite(ys[i]) || !std::isfinite(zs[i])) return start + i;
            points[start + i] = {xs[i], ys[i], zs[i]};
        }
    }
    return points.size();
}

}  // namespace geo_detail

}  // namespace terrain
