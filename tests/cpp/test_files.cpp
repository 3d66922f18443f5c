// The tools' whole-file helpers (tools/files.h) and the loader on paths a platform treats
// specially: a file replaced in place, two spellings of one file, names outside ASCII. Under Wine
// (./run cross mingw) these reach the Windows branches (UTF-16 paths, MoveFileEx, O_EXCL).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "files.h"
#include "test_util.h"

using namespace lmm;

namespace {

std::string temp_path(const std::string& name) {
  return std::string(::testing::TempDir()) + "/" + name + "_" + std::to_string(::getpid());
}

Status write_text(const std::string& path, const std::string& text) {
  return tools::write_file_atomically(path, [&](std::FILE* f) {
    return std::fwrite(text.data(), 1, text.size(), f) == text.size() ? Status::success()
                                                                      : Status(ErrorCode::IoError, "short write");
  });
}

std::string read_text(const std::string& path) {
  std::vector<std::uint8_t> bytes;
  if (!tools::read_file(path, &bytes)) return "<unreadable>";
  return std::string(bytes.begin(), bytes.end());
}

}  // namespace

TEST(Files, WritingReplacesAnExistingFileAndLeavesNoTemporary) {
  const std::string path = temp_path("replace.txt");
  ASSERT_TRUE(write_text(path, "first").ok());
  EXPECT_EQ(read_text(path), "first");
  // Windows' rename refuses an existing target: the helper must still replace it.
  const Status again = write_text(path, "second, longer");
  ASSERT_TRUE(again.ok()) << again.message();
  EXPECT_EQ(read_text(path), "second, longer");
  std::vector<std::uint8_t> none;
  EXPECT_FALSE(tools::read_file(path + ".tmp" + std::to_string(::getpid()), &none));
  std::remove(path.c_str());
}

TEST(Files, SameFileSeesThroughSpellingsButNotAcrossFiles) {
  const std::string a = temp_path("same_a.txt"), b = temp_path("same_b.txt");
  ASSERT_TRUE(write_text(a, "a").ok());
  ASSERT_TRUE(write_text(b, "b").ok());
  const std::string dir = ::testing::TempDir();
  const std::string respelled = dir + "/./" + a.substr(dir.size() + 1);
  EXPECT_TRUE(tools::same_file(a, a));
  EXPECT_TRUE(tools::same_file(a, respelled)) << respelled;
  // Windows' stat() has no inode numbers: two files on one drive must still differ.
  EXPECT_FALSE(tools::same_file(a, b));
  EXPECT_FALSE(tools::same_file(a, temp_path("same_missing.txt")));
  std::remove(a.c_str());
  std::remove(b.c_str());
}

TEST(Files, NamesOutsideAsciiWriteReadAndLoad) {
  // "modèle_модель_模型" in UTF-8: outside any one Windows ANSI code page.
  const std::string path =
      temp_path("mod\xC3\xA8le_\xD0\xBC\xD0\xBE\xD0\xB4\xD0\xB5\xD0\xBB\xD1\x8C_\xE6\xA8\xA1\xE5\x9E\x8B.lmm");
  const Status written = tools::write_model_file(path, test::small_spec());
  ASSERT_TRUE(written.ok()) << written.message();
  std::vector<std::uint8_t> bytes;
  EXPECT_TRUE(tools::read_file(path, &bytes));
  EXPECT_EQ(bytes, tools::serialize(test::small_spec()));
  auto m = Model::load_file(path);
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->file_bytes(), bytes.size());
  // std::remove would read the name in the ANSI code page on Windows; u8path reads it as UTF-8.
  EXPECT_TRUE(std::filesystem::remove(std::filesystem::u8path(path)));
  EXPECT_FALSE(tools::read_file(path, &bytes));
}

TEST(Files, APathThatIsNotUtf8IsAnErrorNotACrash) {
  // A lone continuation byte: Windows cannot name such a file (IoError, "cannot open"); POSIX can,
  // and it does not exist.
  const std::string path = temp_path("bad\x80name.lmm");
  auto m = Model::load_file(path);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), ErrorCode::IoError);
  EXPECT_NE(m.status().message().find("cannot open"), std::string::npos) << m.status().message();
  std::vector<std::uint8_t> bytes;
  EXPECT_FALSE(tools::read_file(path, &bytes));
}
