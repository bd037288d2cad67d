// The ingest pipeline (see ingest.h): read, units, CRS, dedup, WGS 84, vertical datum, ENU, filters.
#include "terrain/ingest/ingest.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "terrain/geo/crs.h"
#include "terrain/ingest/filters.h"

namespace terrain {

double z_unit_to_metres(const std::string& name) {
    if (name == "m") return 1.0;
    if (name == "ft") return 0.3048;
    if (name == "us-ft") return 1200.0 / 3937.0;
    throw std::invalid_argument("unknown z unit '" + name + "' (expected m, ft or us-ft)");
}

namespace {

std::string fmt(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
}

void check_finite(const std::vector<Vec3>& pts, const std::string& label) {
    for (size_t i = 0; i < pts.size(); ++i) {
        const Vec3& p = pts[i];
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
            throw IngestError(label + ": point " + std::to_string(i) + " has a non-finite coordinate (" + fmt(p.x) +
                              ", " + fmt(p.y) + ", " + fmt(p.z) + ")");
    }
}

void check_count(size_t n, const std::string& label, const char* when) {
    if (n < 3)
        throw IngestError(label + ": " + std::to_string(n) + " point" + (n == 1 ? "" : "s") + when +
                          "; a terrain needs at least 3");
}

// Merges points with exactly equal x and y (source coordinates, before any transform, so equal
// inputs stay equal). The survivor of each group takes the place of the group's first point, so
// the output order follows the input and does not depend on the sort.
size_t merge_xy_duplicates(std::vector<Vec3>& pts, DuplicateRule rule) {
    std::vector<uint32_t> order(pts.size());
    std::iota(order.begin(), order.end(), 0u);
    std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
        if (pts[a].x != pts[b].x) return pts[a].x < pts[b].x;
        if (pts[a].y != pts[b].y) return pts[a].y < pts[b].y;
        return a < b;
    });
    std::vector<char> keep(pts.size(), 1);
    size_t merged = 0;
    for (size_t i = 0; i < order.size();) {
        size_t j = i + 1;
        while (j < order.size() && pts[order[j]].x == pts[order[i]].x && pts[order[j]].y == pts[order[i]].y) ++j;
        if (j - i > 1) {
            double z = pts[order[i]].z, sum = 0;
            for (size_t k = i; k < j; ++k) {
                const double zk = pts[order[k]].z;
                if (rule == DuplicateRule::Highest) z = std::max(z, zk);
                if (rule == DuplicateRule::Lowest) z = std::min(z, zk);
                sum += zk;
                if (k > i) keep[order[k]] = 0;
            }
            if (rule == DuplicateRule::Mean) z = sum / static_cast<double>(j - i);
            pts[order[i]].z = z;  // order[i] is the smallest input index of the group
            merged += j - i - 1;
        }
        i = j;
    }
    if (merged == 0) return 0;
    size_t w = 0;
    for (size_t i = 0; i < pts.size(); ++i)
        if (keep[i]) pts[w++] = pts[i];
    pts.resize(w);
    return merged;
}

// Cell size of a raster in metres at the centre of its source extent: map the centre and its two
// neighbours through the same chain as the posts.
double raster_spacing_m(const SourcePoints& src, const ToWgs84& to_wgs, const LocalFrame& frame,
                        Vec3 centre_src) {
    const Vec3 c = to_wgs.apply(centre_src);
    const Vec3 ex = to_wgs.apply({centre_src.x + std::abs(src.cell_size_x), centre_src.y, 0});
    const Vec3 ny = to_wgs.apply({centre_src.x, centre_src.y + std::abs(src.cell_size_y), 0});
    const double h = frame.h0();
    const Vec3 e0 = frame.forward({c.x, c.y, h});
    const double sx = length(frame.forward({ex.x, ex.y, h}) - e0);
    const double sy = length(frame.forward({ny.x, ny.y, h}) - e0);
    return std::max(sx, sy);
}

}  // namespace

double median_nn_distance_xy(const std::vector<Vec3>& pts, size_t sample) {
    const size_t n = pts.size();
    if (n < 2 || sample == 0) return 0;
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (const Vec3& p : pts) {
        x0 = std::min(x0, p.x);
        y0 = std::min(y0, p.y);
        x1 = std::max(x1, p.x);
        y1 = std::max(y1, p.y);
    }
    // A uniform grid with about one point per cell; search rings of cells outwards until the ring
    // distance exceeds the best candidate.
    const double area = std::max((x1 - x0) * (y1 - y0), 1e-12);
    double g = std::sqrt(area / static_cast<double>(n));
    if (!(g > 0)) g = std::max(x1 - x0, y1 - y0) / static_cast<double>(n);
    if (!(g > 0)) return 0;
    const int64_t nx = static_cast<int64_t>((x1 - x0) / g) + 1;
    const int64_t ny = static_cast<int64_t>((y1 - y0) / g) + 1;
    auto cell_of = [&](const Vec3& p) {
        const int64_t cx = std::min(nx - 1, static_cast<int64_t>((p.x - x0) / g));
        const int64_t cy = std::min(ny - 1, static_cast<int64_t>((p.y - y0) / g));
        return std::pair<int64_t, int64_t>(cx, cy);
    };
    std::unordered_map<int64_t, std::vector<uint32_t>> cells;
    cells.reserve(n);
    for (size_t i = 0; i < n; ++i) {
        auto [cx, cy] = cell_of(pts[i]);
        cells[cy * nx + cx].push_back(static_cast<uint32_t>(i));
    }
    const size_t step = std::max<size_t>(1, n / sample);
    std::vector<double> d;
    for (size_t i = 0; i < n; i += step) {
        auto [cx, cy] = cell_of(pts[i]);
        double best = INFINITY;
        for (int64_t r = 0; r <= std::max(nx, ny); ++r) {
            for (int64_t yy = cy - r; yy <= cy + r; ++yy) {
                if (yy < 0 || yy >= ny) continue;
                const bool edge_row = yy == cy - r || yy == cy + r;
                for (int64_t xx = cx - r; xx <= cx + r; xx += edge_row ? 1 : 2 * r) {
                    if (xx >= 0 && xx < nx) {
                        auto it = cells.find(yy * nx + xx);
                        if (it != cells.end())
                            for (uint32_t j : it->second) {
                                if (j == i) continue;
                                const double dx = pts[j].x - pts[i].x, dy = pts[j].y - pts[i].y;
                                best = std::min(best, dx * dx + dy * dy);
                            }
                    }
                    if (r == 0) break;
                }
            }
            // Every point outside rings 0..r is at least r*g away.
            if (best <= (r * g) * (r * g)) break;
        }
        if (std::isfinite(best)) d.push_back(std::sqrt(best));
    }
    if (d.empty()) return 0;
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    return d[d.size() / 2];
}

IngestResult ingest(const std::string& path, const IngestOptions& options) {
    return ingest_points(read_points(path, options.format), options, path);
}

IngestResult ingest_points(SourcePoints src, const IngestOptions& opt, const std::string& label) {
    IngestResult r;
    r.path = label;
    r.format = src.format;
    r.driver = src.driver;
    r.raster_width = src.raster_width;
    r.raster_height = src.raster_height;
    r.counts.read = src.points.size();
    r.counts.nodata = src.nodata_cells;

    std::vector<Vec3>& pts = src.points;
    check_finite(pts, label);
    check_count(pts.size(), label, src.nodata_cells ? " with data (the rest is nodata)" : "");

    // z to metres: an explicit option wins over the file; a file that names no unit is taken as metres
    // (or its horizontal unit, as the reader decided) and flagged "assumed".
    if (!opt.z_units.empty()) {
        r.z_to_metres = z_unit_to_metres(opt.z_units);
        r.z_units_source = "option";
    } else {
        r.z_to_metres = src.z_to_metres > 0 ? src.z_to_metres : 1.0;
        r.z_units_source = src.z_units_known ? "file" : "assumed";
    }
    if (r.z_to_metres != 1.0)
        for (Vec3& p : pts) p.z *= r.z_to_metres;

    Crs crs;
    if (!opt.crs.empty()) {
        crs = Crs::parse(opt.crs);
        r.crs_source = "option";
    } else if (!src.crs_wkt.empty()) {
        crs = Crs::parse(src.crs_wkt);
        r.crs_source = "file";
    } else if (src.crs_name.rfind("EPSG:", 0) == 0) {
        crs = Crs::parse(src.crs_name);  // a code the reader could not resolve: Crs::parse says "unknown CRS"
        r.crs_source = "file";
    } else {
        throw IngestError("no CRS in " + label + "; give one with --crs EPSG:NNNN");
    }
    r.crs_name = crs.name();
    if (r.crs_source == "file" && !src.crs_name.empty() && r.crs_name.rfind("EPSG:", 0) != 0)
        r.crs_name = src.crs_name;
    r.crs_wkt = crs.wkt();

    if (!r.is_raster()) {  // raster posts sit on a grid: distinct by construction
        r.counts.duplicates_merged = merge_xy_duplicates(pts, opt.duplicates);
        check_count(pts.size(), label, " with distinct x, y");
    }

    Vec3 src_lo = pts[0], src_hi = pts[0];
    for (const Vec3& p : pts) {
        src_lo = {std::min(src_lo.x, p.x), std::min(src_lo.y, p.y), 0};
        src_hi = {std::max(src_hi.x, p.x), std::max(src_hi.y, p.y), 0};
    }

    const ToWgs84 to_wgs(crs);
    to_wgs.apply(pts);
    for (const Vec3& p : pts)
        if (p.y < -90 || p.y > 90)
            throw IngestError(label + ": latitude " + fmt(p.y) + " out of range after the transform from " +
                              r.crs_name + " (is the CRS right?)");

    const std::string vertical = !crs.vertical_code().empty() ? crs.vertical_code() : src.vertical_crs;
    r.vertical = apply_vertical_datum(pts, opt.vertical_datum, vertical);

    r.frame = LocalFrame::centred_on(pts);
    r.enu = r.frame.forward(pts);
    r.lonlath = std::move(pts);

    bool filtered = false;
    if (opt.outlier_removal) {
        r.counts.outliers_removed =
            ingest_detail::remove_statistical_outliers(r.enu, opt.outlier_k, opt.outlier_stddev);
        filtered = r.counts.outliers_removed > 0;
    }
    if (opt.voxel_size > 0) {
        r.counts.thinned = ingest_detail::voxel_thin(r.enu, opt.voxel_size);
        filtered = true;
    }
    if (r.is_raster() && !filtered) r.raster_cells = std::move(src.raster_cells);
    if (filtered) {
        check_count(r.enu.size(), label, " left after filtering");
        r.lonlath = r.frame.reverse(r.enu);
    }

    r.bounds = {INFINITY, INFINITY, -INFINITY, -INFINITY};
    r.z_range = {INFINITY, -INFINITY};
    for (const Vec3& p : r.lonlath) {
        r.bounds[0] = std::min(r.bounds[0], p.x);
        r.bounds[1] = std::min(r.bounds[1], p.y);
        r.bounds[2] = std::max(r.bounds[2], p.x);
        r.bounds[3] = std::max(r.bounds[3], p.y);
        r.z_range[0] = std::min(r.z_range[0], p.z);
        r.z_range[1] = std::max(r.z_range[1], p.z);
    }

    if (r.is_raster() && opt.voxel_size <= 0 && src.cell_size_x != 0 && src.cell_size_y != 0) {
        const Vec3 centre{0.5 * (src_lo.x + src_hi.x), 0.5 * (src_lo.y + src_hi.y), 0};
        r.post_spacing_m = raster_spacing_m(src, to_wgs, r.frame, centre);
        r.post_spacing_source = "raster cell size";
    } else {
        r.post_spacing_m = median_nn_distance_xy(r.enu);
        r.post_spacing_source = "median nearest-neighbour distance";
    }
    return r;
}

}  // namespace terrain
