#pragma once
/// Writing a file so that a reader (or a crash) only ever sees the old
/// content or the complete new content (CONTRACT.md §7: no half-written output).

#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace pointcal::datasets {

/// Writes `content` to a hidden temporary file in the same folder (named
/// with the process id), flushes and fsyncs it, renames it over `path` and
/// fsyncs the folder. The folder must exist. On any failure the temporary
/// file is removed and a FileError naming `path` is thrown.
/// `before_rename`, when given, runs after the fsync and before the rename:
/// a test seam to simulate a crash at the worst moment.
void write_file_atomically(const std::filesystem::path& path, std::string_view content,
                           const std::function<void()>& before_rename = {});

/// Checks, without creating anything, that the directory `dir` exists and
/// is writable or could be created: its nearest existing ancestor is a
/// writable directory. Lets a command refuse an unusable --out before it
/// works for minutes (and leaves nothing behind when it refuses).
/// Throws FileError naming `dir`.
void check_output_directory(const std::filesystem::path& dir);

/// A command's set of output files: `out_dir` is created, then each file is
/// written atomically in the given order (put the one that says the run is
/// complete, result.yaml, last); a failure part way removes the files this
/// call wrote (and out_dir when it made it), so no partial set is left.
/// `stale`: files of an earlier run that this run must not leave beside its
/// outputs (a calibrated.urdf when this result is rejected), removed once
/// every output is written.
void write_output_set(const std::filesystem::path& out_dir,
                      const std::vector<std::pair<std::filesystem::path, std::string>>& outputs,
                      const std::vector<std::filesystem::path>& stale = {});

}  // namespace pointcal::datasets
