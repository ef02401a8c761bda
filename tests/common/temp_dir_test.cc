// Every test process writes its files in a directory of its own (tests/support/test_main.cc), so
// two tests that run at once never see each other's files.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace {

TEST(TestMain, EveryTestProcessHasItsOwnTemporaryDirectory) {
  namespace fs = std::filesystem;
  const fs::path dir = testing::TempDir();
  const std::string name = dir.parent_path().filename().string();  // TempDir() ends in '/'
  EXPECT_EQ(name.rfind("fdp-test-" + std::to_string(::getpid()) + "-", 0), 0u) << dir;
  ASSERT_TRUE(fs::is_directory(dir)) << dir;
  struct stat st {};
  ASSERT_EQ(::stat(dir.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0700u) << "mkdtemp makes it private";
  EXPECT_EQ(st.st_uid, ::getuid());
}

}  // namespace
