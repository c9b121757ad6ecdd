// write_file_atomically: a writer killed between fsync and rename leaves the
// old file intact (CONTRACT.md §7: never a half-written output).
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "pointcal/datasets/atomic_file.hpp"
#include "pointcal/datasets/file_error.hpp"

namespace fs = std::filesystem;
using pointcal::datasets::FileError;
using pointcal::datasets::write_file_atomically;

namespace {

struct TempDir {
  fs::path path;
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path = fs::temp_directory_path() / ("pointcal-atomic-" + std::to_string(::getpid()) + "-" + info->name());
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int count_entries(const fs::path& dir) {
  int n = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir)) ++n;
  return n;
}

}  // namespace

TEST(AtomicFile, WritesAndReplaces) {
  TempDir dir;
  const fs::path file = dir.path / "result.yaml";
  write_file_atomically(file, "first\n");
  EXPECT_EQ(read_text(file), "first\n");
  write_file_atomically(file, std::string(100000, 'x'));
  EXPECT_EQ(read_text(file), std::string(100000, 'x'));
  EXPECT_EQ(count_entries(dir.path), 1);  // no temporary left behind
}

TEST(AtomicFile, WriterKilledBeforeRenameLeavesTheOldFile) {
  TempDir dir;
  const fs::path file = dir.path / "dataset.yaml";
  write_file_atomically(file, "old content\n");
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // The crash at the worst moment: new content fully on disk, not yet renamed.
    try {
      write_file_atomically(file, "new content that must never be seen half-written\n", [] { ::_exit(42); });
    } catch (...) {
    }
    ::_exit(1);  // the hook did not run
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 42);
  EXPECT_EQ(read_text(file), "old content\n");
  // The next write succeeds regardless of the dead writer's temporary.
  write_file_atomically(file, "next\n");
  EXPECT_EQ(read_text(file), "next\n");
}

TEST(AtomicFile, FailureBeforeRenameRemovesTheTemporary) {
  TempDir dir;
  const fs::path file = dir.path / "out.yaml";
  write_file_atomically(file, "old\n");
  EXPECT_THROW(write_file_atomically(file, "new\n", [] { throw std::runtime_error("interrupted"); }), std::runtime_error);
  EXPECT_EQ(read_text(file), "old\n");
  EXPECT_EQ(count_entries(dir.path), 1);
}

TEST(AtomicFile, MissingFolderNamesThePath) {
  const fs::path file = "/nonexistent-pointcal-dir/out.yaml";
  try {
    write_file_atomically(file, "x");
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), file.string());
    EXPECT_NE(std::string(e.what()).find("No such file"), std::string::npos) << e.what();
  }
}
