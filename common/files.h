// Small file helpers: atomic writes of every file the harness produces, reads, config paths.
#pragma once

#include <sys/types.h>

#include <string>

#include "common/status.h"

namespace eh {

/// Whether WriteFileAtomically creates a missing folder (configuration files) or refuses
/// (outputs the user named: a typo in a folder name is an error, not a new folder).
enum class FolderPolicy { kCreate, kMustExist };

/// Writes `text` to `path` atomically (a new temporary file in the same folder, made with
/// O_EXCL under a random name, fsync, then rename), so a reader never sees half a file, a
/// failed write leaves the old one, and a link planted beside it cannot redirect the write (a
/// link at `path` itself is replaced, its target untouched). The file gets permissions
/// `mode`. Failures (full disk, read-only or missing folder) are kWrite. `fail_with` (an errno,
/// 0 = none) makes the write fail after half of `text` reached the temporary file, as a disk
/// filling up would: the fault-injection tests' hook (harness/run/fault.h).
Status WriteFileAtomically(const std::string& path, const std::string& text, mode_t mode = 0644,
                           FolderPolicy folder = FolderPolicy::kCreate, int fail_with = 0);

/// The whole file; kNotFound if it cannot be opened.
Result<std::string> ReadWholeFile(const std::string& path);

/// $`env_var` if set, else $XDG_CONFIG_HOME/evalharness/`file_name`, else
/// ~/.config/evalharness/`file_name`.
std::string ConfigFilePath(const char* env_var, const std::string& file_name);

}  // namespace eh
