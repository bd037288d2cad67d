#include "service/commands/commands.h"

namespace terrain::cli {

// One line per subcommand; each is defined in service/commands/<name>.cpp.
extern const Command mesh_info_command;
extern const Command tile_command;
extern const Command info_command;
extern const Command triangulate_command;
extern const Command serve_command;
extern const Command tile_info_command;
extern const Command hausdorff_command;
extern const Command simplify_command;

const std::vector<Command>& commands() {
    static const std::vector<Command> all = {
        info_command, triangulate_command, simplify_command, hausdorff_command,
        tile_command, tile_info_command, mesh_info_command, serve_command,
    };
    return all;
}

}  // namespace terrain::cli
