#pragma once
// Output files appear whole or not at all: the text is written to a temporary
// file beside the target and renamed over it once complete, so an interrupted
// or failed run never leaves a partial result that looks finished.
//
// What is never destroyed: a path that names a device or a pipe (/dev/null,
// /dev/stdout, a FIFO) is written to directly, never renamed over (as root a
// rename would replace /dev/null with a regular file); a symlink stays a
// symlink (the file it points to is replaced); a directory is refused.
#include <functional>
#include <initializer_list>
#include <ostream>
#include <string>

namespace asnde {

/// Writes `text` to `path` atomically. Throws InputError naming the path on failure.
void write_file_atomic(const std::string& path, const std::string& text);
/// The same, the text written by `write` as it goes (files too large to hold in
/// memory); an exception from `write` removes the temporary file.
void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write);

/// Refuses (InputError, before anything is written) an output path that names
/// the same file as one of the inputs (empty ones are skipped).
void refuse_output_over_inputs(const std::string& out, std::initializer_list<std::string> inputs);

}  // namespace asnde
