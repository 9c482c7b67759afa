#pragma once
// Helpers shared by the fuzz targets whose readers take a file name: the input is written to a
// scratch file (one directory per fuzzing process, removed at exit) and read back from there.
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace tileloc_fuzz {

inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    std::string tmpl = (std::filesystem::temp_directory_path() / "tileloc-fuzz-XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) std::abort();
    std::filesystem::path d(tmpl);
    static struct Cleanup {
      std::filesystem::path d;
      ~Cleanup() { std::error_code ec; std::filesystem::remove_all(d, ec); }
    } cleanup{d};
    return d;
  }();
  return dir;
}

inline std::filesystem::path write_scratch(const std::string& name, const uint8_t* data, size_t size) {
  const auto p = scratch_dir() / name;
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!f) std::abort();
  return p;
}

}  // namespace tileloc_fuzz
