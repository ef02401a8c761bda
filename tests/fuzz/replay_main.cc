// Runs a fuzz target over files without libFuzzer (the default build): ctest replays each
// target's corpus. `--write-seeds DIR` writes the target's seeds as files (how the corpus began).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "tests/fuzz/fuzz_target.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "--write-seeds") {
    fs::create_directories(argv[2]);
    int i = 0;
    for (const auto& s : fdp::fuzz::seeds()) {
      std::ofstream(fs::path(argv[2]) / ("seed-" + std::to_string(i++)), std::ios::binary) << s;
    }
    std::printf("%d seeds written to %s\n", i, argv[2]);
    return 0;
  }
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR_OR_FILE... | --write-seeds DIR\n", argv[0]);
    return 2;
  }
  size_t n = 0;
  auto run = [&](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    ++n;
  };
  for (int i = 1; i < argc; ++i) {
    if (fs::is_directory(argv[i])) {
      for (const auto& e : fs::directory_iterator(argv[i]))
        if (e.is_regular_file()) run(e.path());
    } else {
      run(argv[i]);
    }
  }
  if (n == 0) {
    std::fprintf(stderr, "%s: no inputs found in the given paths\n", argv[0]);
    return 1;
  }
  std::printf("%zu inputs replayed\n", n);
  return 0;
}
