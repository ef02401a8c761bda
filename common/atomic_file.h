#pragma once
// Files that readers see whole or not at all: checkpoints, reports.
#include <string>
#include <string_view>

namespace fdp::files {

// Writes `bytes` to `path` through a temporary beside it (unique per process), fsync, rename
// over `path`, then fsync of the directory so the rename survives a crash. On any failure (a
// full disk, a file-size limit, a missing directory) the temporary is removed, the old file is
// left as it was, and the error names `what`, the path and the system's reason.
void write_atomically(const std::string& path, std::string_view bytes, std::string_view what);

}  // namespace fdp::files
