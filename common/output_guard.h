#pragma once
// Output files are never silently overwritten: every command that writes a
// file asks here first (before any work, so a refusal costs nothing) and is
// refused unless the user passed --force. Appending/resuming outputs (compare
// and sweep --out, solve --out) are not guarded: adding to them is their
// documented meaning.
#include <string>
#include <vector>

namespace pneuma {

/// CheckOutputPath (output_file.h): throws std::invalid_argument "PATH exists;
/// not overwriting it (pass --force to replace it)" when `path` exists and
/// !force, and also when its folder is missing or, with force, when `path` is
/// not a regular file. An empty path is not an output.
void GuardOutputFile(const std::string& path, bool force);
/// The same for several files.
void GuardOutputFiles(const std::vector<std::string>& paths, bool force);
/// An output directory: refused when any of DIR/NAME exists (the files this
/// command writes there) and !force, or is not a regular file; other files in
/// DIR are not ours and are left alone.
void GuardOutputDir(const std::string& dir, const std::vector<std::string>& names, bool force);
/// The files `pneuma report` / --report write into their directory.
const std::vector<std::string>& ReportFileNames();

}  // namespace pneuma
