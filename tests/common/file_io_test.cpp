// common/file_io: whole-file reads, atomic writes and the descriptor owner, on real files in a
// temporary folder (and a real pipe).
#include "jamflow/common/file_io.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace fs = std::filesystem;
using jamflow::common::FileDescriptor;
using jamflow::common::FileError;
using jamflow::common::folder_of;
using jamflow::common::read_file;
using jamflow::common::read_file_bytes;
using jamflow::common::write_all;
using jamflow::common::write_file_atomically;

namespace {

class FileIo : public ::testing::Test {
 protected:
  void SetUp() override {
    m_dir = fs::temp_directory_path() / ("jamflow-file-io-" + std::to_string(::getpid()) + "-" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(m_dir);
    fs::create_directories(m_dir);
  }
  void TearDown() override { fs::remove_all(m_dir); }

  std::string path(const std::string& name) const { return (m_dir / name).string(); }
  // Every name in the folder other than `keep`: the temporaries a write left behind.
  std::vector<std::string> others_than(const std::string& keep) const {
    std::vector<std::string> out;
    for (const auto& entry : fs::directory_iterator(m_dir)) {
      if (entry.path().filename() != keep) out.push_back(entry.path().filename().string());
    }
    return out;
  }

  fs::path m_dir;
};

bool is_open(int fd) { return ::fcntl(fd, F_GETFD) != -1; }

std::string binary_text() {
  std::string text;
  for (int i = 0; i < 70000; ++i) text.push_back(static_cast<char>(i * 37 % 256));  // NUL bytes included
  return text;
}

}  // namespace

TEST_F(FileIo, AWrittenFileReadsBackByteForByte) {
  const std::string text = binary_text();
  write_file_atomically(path("state"), text);
  EXPECT_EQ(read_file(path("state")), text);
  const std::vector<unsigned char> bytes = read_file_bytes(path("state"));
  EXPECT_EQ(bytes, std::vector<unsigned char>(text.begin(), text.end()));
  write_file_atomically(path("empty"), std::string());
  EXPECT_EQ(read_file(path("empty")), "");
}

TEST_F(FileIo, AWriteReplacesTheOldFileAndLeavesNoTemporary) {
  write_file_atomically(path("result.json"), std::string("old"));
  const std::vector<unsigned char> next = {'n', 'e', 'w', 0, 1};
  write_file_atomically(path("result.json"), next);
  EXPECT_EQ(read_file_bytes(path("result.json")), next);
  EXPECT_TRUE(others_than("result.json").empty());
}

TEST_F(FileIo, TheModeIsTheOneAskedForLessTheUmask) {
  const mode_t before = ::umask(022);
  write_file_atomically(path("private"), std::string("secret"), 0600);
  write_file_atomically(path("shared"), std::string("open"), 0666);
  ::umask(before);
  EXPECT_EQ(fs::status(path("private")).permissions(), fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_EQ(fs::status(path("shared")).permissions(),
            fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read | fs::perms::others_read);
}

TEST_F(FileIo, AMissingFileIsAFileErrorNamingThePathAndTheCause) {
  try {
    (void)read_file(path("absent"));
    FAIL() << "read_file of a missing file returned";
  } catch (const FileError& error) {
    EXPECT_EQ(error.error_number(), ENOENT);
    EXPECT_EQ(std::string(error.what()), "cannot open '" + path("absent") + "': No such file or directory");
  }
  EXPECT_THROW((void)read_file_bytes(m_dir.string()), FileError);  // a folder: read(2) says EISDIR
}

TEST_F(FileIo, AWriteIntoAMissingFolderFailsAtTheTemporary) {
  const std::string target = path("gone/result.json");
  try {
    write_file_atomically(target, std::string("x"));
    FAIL() << "the write into a missing folder returned";
  } catch (const FileError& error) {
    EXPECT_EQ(error.error_number(), ENOENT);
    EXPECT_NE(std::string(error.what()).find("cannot create '" + target + ".tmp."), std::string::npos) << error.what();
  }
  EXPECT_TRUE(others_than("").empty());
}

TEST_F(FileIo, AFailedRenameKeepsTheTargetAndRemovesTheTemporary) {
  // A folder that holds a file cannot be replaced by a file: rename(2) fails.
  fs::create_directories(m_dir / "taken");
  std::ofstream(m_dir / "taken" / "inside") << "kept";
  try {
    write_file_atomically(path("taken"), std::string("new"));
    FAIL() << "rename onto a non-empty folder returned";
  } catch (const FileError& error) {
    EXPECT_EQ(std::string(error.what()).rfind("cannot rename onto '" + path("taken") + "'", 0), 0u) << error.what();
  }
  EXPECT_EQ(read_file(path("taken/inside")), "kept");
  EXPECT_TRUE(others_than("taken").empty());
}

TEST_F(FileIo, ThreadsWritingOnePathLeaveOneWholeVersion) {
  constexpr int k_threads = 8;
  constexpr int k_writes = 40;
  std::vector<std::string> versions;
  for (int t = 0; t < k_threads; ++t) versions.emplace_back(100000 + t * 1000, static_cast<char>('a' + t));
  std::vector<std::thread> writers;
  writers.reserve(k_threads);
  for (int t = 0; t < k_threads; ++t) {
    writers.emplace_back([&, t] {
      for (int i = 0; i < k_writes; ++i) write_file_atomically(path("shared.ckpt"), versions[t]);
    });
  }
  for (auto& writer : writers) writer.join();
  const std::string last = read_file(path("shared.ckpt"));
  bool whole = false;
  for (const auto& version : versions) whole = whole || last == version;
  EXPECT_TRUE(whole) << "a torn file of " << last.size() << " bytes";
  EXPECT_TRUE(others_than("shared.ckpt").empty());
}

TEST_F(FileIo, TheFolderOfAPath) {
  EXPECT_EQ(folder_of("state.ckpt"), ".");
  EXPECT_EQ(folder_of("/var/data/state.ckpt"), "/var/data");
  EXPECT_EQ(folder_of("data/spool/1.json"), "data/spool");
  jamflow::common::sync_folder_of(path("missing/x"));  // best effort: no throw for a missing folder
}

TEST(FileDescriptorOwner, ClosesOnceOnDestructionAndNotAfterARelease) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  {
    FileDescriptor read_end(fds[0]);
    FileDescriptor moved(std::move(read_end));
    EXPECT_FALSE(read_end.valid());  // NOLINT(bugprone-use-after-move): the moved-from state is the contract
    EXPECT_EQ(moved.get(), fds[0]);
    EXPECT_TRUE(is_open(fds[0]));
  }
  EXPECT_FALSE(is_open(fds[0]));
  int kept = -1;
  {
    FileDescriptor write_end(fds[1]);
    kept = write_end.release();
    EXPECT_FALSE(write_end.valid());
  }
  EXPECT_TRUE(is_open(kept));
  FileDescriptor again(kept);
  EXPECT_EQ(again.close(), 0);
  EXPECT_FALSE(is_open(kept));
  EXPECT_EQ(again.close(), 0);  // closing nothing is no error
}

TEST(FileDescriptorOwner, AMoveAssignmentClosesTheDescriptorItReplaces) {
  int first[2];
  int second[2];
  ASSERT_EQ(::pipe(first), 0);
  ASSERT_EQ(::pipe(second), 0);
  ::close(first[1]);
  ::close(second[1]);
  FileDescriptor held(first[0]);
  held = FileDescriptor(second[0]);
  EXPECT_FALSE(is_open(first[0]));
  EXPECT_TRUE(is_open(second[0]));
  EXPECT_EQ(held.get(), second[0]);
}

TEST(WriteAll, WritesPastAPipesCapacityWhileItIsRead) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const FileDescriptor read_end(fds[0]);
  FileDescriptor write_end(fds[1]);
  const std::string text = binary_text() + binary_text();  // 140 kB, twice a pipe's 64 KiB
  std::string received;
  std::thread reader([&] {
    char buffer[4096];
    ssize_t n = 0;
    while ((n = ::read(read_end.get(), buffer, sizeof buffer)) > 0)
      received.append(buffer, static_cast<std::size_t>(n));
  });
  EXPECT_EQ(write_all(write_end.get(), text), 0);
  EXPECT_EQ(write_end.close(), 0);
  reader.join();
  EXPECT_EQ(received, text);
  EXPECT_EQ(write_all(read_end.get(), "x"), EBADF);  // the read end of a pipe takes no write
}
