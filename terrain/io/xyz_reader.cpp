// XYZ / CSV / PTS text point clouds: one point per line, "x y z [more columns]", separated by
// whitespace, commas or semicolons. An optional non-numeric header line, '#' comments and blank
// lines are skipped; a Leica PTS count line (a single integer first) is skipped too.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "terrain/io/readers.h"

namespace terrain::io_detail {

namespace {

bool is_separator(char c) { return c == ' ' || c == '\t' || c == ',' || c == ';' || c == '\r'; }

// Splits a line into at most `max` numeric fields. Returns the number of fields seen (all of them,
// numeric or not) in `fields`, and whether the first three parsed as numbers.
struct Parsed {
    int fields = 0;
    int numeric = 0;  // leading fields that parsed as numbers
    double v[3] = {0, 0, 0};
    std::string_view bad;  // first non-numeric token among the first three
};

Parsed parse_line(std::string_view line) {
    Parsed r;
    size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && is_separator(line[i])) ++i;
        if (i >= line.size()) break;
        size_t j = i;
        while (j < line.size() && !is_separator(line[j])) ++j;
        std::string_view tok = line.substr(i, j - i);
        if (r.fields < 3 && r.numeric == r.fields) {
            const char* b = tok.data();
            const char* e = b + tok.size();
            // from_chars does not take a leading '+'; skip one, but not before a second sign
            // ("+-6" is not a number to strtod, nor to the upload probe that uses it).
            if (*b == '+' && e - b > 1 && b[1] != '-') ++b;
            double d;
            auto [ptr, ec] = std::from_chars(b, e, d);
            if (ec == std::errc() && ptr == e) r.v[r.numeric++] = d;
            else r.bad = tok;
        }
        ++r.fields;
        if (r.fields >= 3 && r.numeric == 3) break;  // the rest is ignored
        i = j;
    }
    return r;
}

}  // namespace

SourcePoints read_xyz(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw ReadError(path + ": cannot open for reading");
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    if (ec) throw ReadError(path + ": cannot open: " + ec.message());

    SourcePoints out;
    out.format = "xyz";
    out.points.reserve(size / 24);
    size_t line_no = 0;
    bool first_data_line = true;
    auto handle = [&](std::string_view line) {
        ++line_no;
        if (size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
        Parsed p = parse_line(line);
        if (p.fields == 0) return;
        const bool was_first = first_data_line;
        first_data_line = false;
        if (p.numeric < p.fields && p.numeric < 3) {
            if (was_first) return;  // header line ("x,y,z" or "X Y Z intensity")
            throw ReadError(path + ": line " + std::to_string(line_no) + ": \"" + std::string(p.bad) +
                            "\" is not a number (expected x y z)");
        }
        if (p.numeric < 3) {
            // A lone integer first line is a PTS point count.
            if (was_first && p.fields == 1 && p.v[0] >= 0 && std::floor(p.v[0]) == p.v[0]) return;
            throw ReadError(path + ": line " + std::to_string(line_no) + ": " + std::to_string(p.fields) +
                            " column" + (p.fields == 1 ? "" : "s") + ", expected at least 3 (x y z)");
        }
        if (!std::isfinite(p.v[0]) || !std::isfinite(p.v[1]) || !std::isfinite(p.v[2]))
            throw ReadError(path + ": line " + std::to_string(line_no) + ": NaN or infinite coordinate");
        out.points.push_back({p.v[0], p.v[1], p.v[2]});
    };

    // Blocks of 1 MiB; a line split by a block boundary is carried into the next block.
    constexpr size_t kBlock = 1 << 20;
    std::vector<char> buf(std::min<size_t>(kBlock, size + 1));  // a small file needs no 1 MiB buffer
    std::string carry;
    while (f) {
        f.read(buf.data(), static_cast<std::streamsize>(buf.size()));
        const size_t n = static_cast<size_t>(f.gcount());
        if (n == 0) break;
        std::string_view block(buf.data(), n);
        if (block.find('\0') != std::string_view::npos) throw ReadError(path + ": not a text file (contains NUL bytes)");
        size_t pos = 0;
        if (!carry.empty()) {
            size_t end = block.find('\n');
            if (end == std::string_view::npos) {
                carry.append(block);
                if (carry.size() > (64u << 20)) throw ReadError(path + ": line " + std::to_string(line_no + 1) + " is longer than 64 MiB");
                continue;
            }
            carry.append(block.substr(0, end));
            handle(carry);
            carry.clear();
            pos = end + 1;
        }
        for (;;) {
            size_t end = block.find('\n', pos);
            if (end == std::string_view::npos) break;
            handle(block.substr(pos, end - pos));
            pos = end + 1;
        }
        carry.assign(block.substr(pos));
    }
    if (!carry.empty()) handle(carry);
    out.declared_points = out.points.size();
    return out;
}

}  // namespace terrain::io_detail
