// The server's own calibration recordings (<path>.json + <path>.f32, calib::load_recording).
// Input: the JSON, a NUL byte, then the .f32 bytes; both are written to a per-process temp dir
// as rec.json / rec.f32. load_recording promises a DataError naming the file on any failure.
#include <unistd.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>

#include "reach/calib/protocol.hpp"
#include "reach/core/errors.hpp"

namespace fs = std::filesystem;

namespace {
const fs::path& dir() {
  static const fs::path d = [] {
    auto p = fs::temp_directory_path() / ("reach-fuzz-rec-" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p;
  }();
  return d;
}
void write(const fs::path& p, const std::uint8_t* b, std::size_t n) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b), static_cast<std::streamsize>(n));
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto* nul = std::find(data, data + size, std::uint8_t{0});
  const std::size_t json_n = static_cast<std::size_t>(nul - data);
  write(dir() / "rec.json", data, json_n);
  const std::size_t bin_off = std::min(size, json_n + 1);
  write(dir() / "rec.f32", data + bin_off, size - bin_off);
  try {
    const auto rec = reach::calib::load_recording(dir() / "rec.json");
    (void)rec;
  } catch (const reach::Error&) {
  }
  return 0;
}
