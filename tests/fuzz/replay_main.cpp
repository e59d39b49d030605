// The fuzz targets without libFuzzer, for `make test` (each target runs in CI for a
// bounded time on its committed corpus): every corpus file once, then a fixed number of
// mutations of them (bit flips, byte changes, inserts, deletes, truncations, splices) from a
// fixed seed, so a run is the same everywhere. A crash, an abort or an escaping exception fails
// the test; the libFuzzer build (make fuzz) explores with coverage instead.
// Usage: <target>_replay CORPUS_DIR N_MUTATIONS
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

std::uint64_t next(std::uint64_t& s) {  // splitmix64
  std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR N_MUTATIONS\n", argv[0]);
    return 2;
  }
  std::vector<std::vector<std::uint8_t>> corpus;
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(argv[1]))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());  // directory order differs between machines
  for (const auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    corpus.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  if (corpus.empty()) {
    std::fprintf(stderr, "%s: no corpus files in %s\n", argv[0], argv[1]);
    return 2;
  }
  for (const auto& c : corpus) LLVMFuzzerTestOneInput(c.data(), c.size());
  const long n = std::atol(argv[2]);
  std::uint64_t seed = 20261214;
  constexpr std::size_t kMaxSize = 1 << 16;
  for (long i = 0; i < n; ++i) {
    std::vector<std::uint8_t> x = corpus[next(seed) % corpus.size()];
    const int edits = 1 + static_cast<int>(next(seed) % 8);
    for (int k = 0; k < edits; ++k) {
      const std::size_t at = x.empty() ? 0 : next(seed) % x.size();
      switch (next(seed) % 7) {
        case 0: if (!x.empty()) x[at] ^= static_cast<std::uint8_t>(1u << (next(seed) % 8)); break;
        case 1: if (!x.empty()) x[at] = static_cast<std::uint8_t>(next(seed)); break;
        case 2: if (x.size() < kMaxSize) x.insert(x.begin() + static_cast<long>(at), static_cast<std::uint8_t>(next(seed))); break;
        case 3: if (!x.empty()) x.erase(x.begin() + static_cast<long>(at)); break;
        case 4: x.resize(at); break;
        case 5: {  // an interesting value: 0, 0xFF.., a sign bit
          static const std::uint8_t v[] = {0x00, 0xFF, 0x7F, 0x80, 0x01, 0xFE};
          if (!x.empty()) x[at] = v[next(seed) % sizeof v];
          break;
        }
        default: {  // splice a piece of another corpus entry in
          const auto& o = corpus[next(seed) % corpus.size()];
          if (o.empty()) break;
          const std::size_t from = next(seed) % o.size(), len = std::min<std::size_t>(o.size() - from, 1 + next(seed) % 64);
          if (x.size() + len <= kMaxSize) x.insert(x.begin() + static_cast<long>(at), o.begin() + static_cast<long>(from), o.begin() + static_cast<long>(from + len));
        }
      }
    }
    LLVMFuzzerTestOneInput(x.data(), x.size());
  }
  std::printf("%s: %zu corpus inputs and %ld mutations, no crash\n", argv[0], corpus.size(), n);
  return 0;
}
