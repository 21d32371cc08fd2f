#include "reports/atomic_file.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "models/error.hpp"

namespace asnde {

namespace fs = std::filesystem;

void write_file_atomic(const std::string& path, const std::string& text) {
  write_file_atomic(path, [&](std::ostream& out) { out << text; });
}

void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& write) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);  // follows symlinks
  if (!ec && fs::exists(st) && fs::is_directory(st))
    throw InputError(path, "", "is a directory", "name a file to write");
  if (!ec && fs::exists(st) && !fs::is_regular_file(st)) {
    // A device or a pipe: written to as it is.
    std::ofstream out(path, std::ios::binary);
    write(out);
    out.flush();
    if (!out) throw InputError(path, "", "writing the output failed");
    return;
  }
  // Through a symlink, the file it points to is replaced; the link stays.
  std::string target = path;
  if (fs::is_symlink(fs::symlink_status(path, ec))) {
    const fs::path t = fs::weakly_canonical(path, ec);
    if (ec) throw InputError(path, "", "cannot resolve the symlink: " + ec.message());
    target = t.string();
  }
  const std::string tmp = target + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out)
      throw InputError(path, "", "cannot create the output file", "check that the directory exists and is writable");
    try {
      write(out);
    } catch (...) {
      out.close();
      std::remove(tmp.c_str());
      throw;
    }
    out.flush();
    if (!out) {
      out.close();
      std::remove(tmp.c_str());
      throw InputError(path, "", "writing the output failed (disk full?)");
    }
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw InputError(path, "", "cannot move the finished output into place: " + ec.message());
  }
}

void refuse_output_over_inputs(const std::string& out, std::initializer_list<std::string> inputs) {
  if (out.empty()) return;
  std::error_code ec;
  if (!fs::exists(out, ec)) return;
  const fs::file_status st = fs::status(out, ec);
  if (ec || !fs::is_regular_file(st)) return;  // devices and pipes are never replaced
  for (const std::string& in : inputs) {
    if (in.empty() || !fs::exists(in, ec)) continue;
    if (fs::equivalent(out, in, ec) && !ec)
      throw InputError(out, "", "the output would overwrite an input of this command (" + in + ")",
                       "write the output to another file");
  }
}

}  // namespace asnde
