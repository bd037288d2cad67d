// Command-line parsing for the terrain-lod subcommands: positionals plus `--name value` options
// and `--flag` switches, each declared by the subcommand so that a typo is an error, not ignored.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace terrain::cli {

// A wrong command line: main prints the message and the subcommand's usage, exit code 2.
struct UsageError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

class Args {
public:
    Args(const std::vector<std::string>& argv, const std::set<std::string>& value_options,
         const std::set<std::string>& flag_options);

    const std::vector<std::string>& positional() const { return positional_; }
    // The one positional argument at `index`, or a UsageError naming `what`.
    const std::string& positional(size_t index, const char* what) const;
    std::optional<std::string> get(const std::string& name) const;
    std::string get(const std::string& name, const std::string& fallback) const;
    double get_double(const std::string& name, double fallback) const;
    long long get_int(const std::string& name, long long fallback) const;
    bool has(const std::string& flag) const { return flags_.count(flag) > 0; }

private:
    std::vector<std::string> positional_;
    std::map<std::string, std::string> values_;
    std::set<std::string> flags_;
};

}  // namespace terrain::cli
