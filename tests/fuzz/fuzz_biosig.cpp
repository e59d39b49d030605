// GDF / EDF / BDF through libbiosig (eeg::read_biosig, what a recording upload goes through).
// The input is written to a per-process temp file first (libbiosig reads paths). read_biosig
// promises a DataError naming the file on any failure. libbiosig itself is not instrumented:
// ASan sees its heap use only through the allocator and the intercepted libc calls.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>

#include "reach/core/errors.hpp"
#include "reach/eeg/biosig_reader.hpp"

namespace fs = std::filesystem;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const fs::path file = [] {
    auto d = fs::temp_directory_path() / ("reach-fuzz-biosig-" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d / "in.gdf";
  }();
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    const auto rec = reach::eeg::read_biosig(file);
    (void)rec;
  } catch (const reach::Error&) {
  }
  return 0;
}
