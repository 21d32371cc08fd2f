#pragma once
// Output files appear whole or not at all: the text is written to a temporary
// file beside the target and renamed over it once complete, so an interrupted
// or failed run never leaves a partial result that looks finished.
#include <string>

namespace asnde {

/// Writes `text` to `path` atomically. Throws InputError naming the path on failure.
void write_file_atomic(const std::string& path, const std::string& text);

}  // namespace asnde
