// Checked writes: what the disk refuses stays queued, and an atomic write either replaces
// the file whole or leaves it as it was.
#include "common/durable_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace qdfleet {
namespace {

std::string read_all(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(AppendFile, KeepsWhatTheDiskRefusedForTheNextWrite) {
  AppendFile full;
  full.open("/dev/full");  // every write: ENOSPC
  full.append("1,2,3\n");
  EXPECT_FALSE(full.write());
  EXPECT_TRUE(full.pending());
  EXPECT_NE(full.error().find("No space left"), std::string::npos) << full.error();
  full.append("4,5,6\n");
  EXPECT_FALSE(full.write());
  EXPECT_TRUE(full.pending());
}

TEST(AppendFile, WritesEverythingQueuedInOrder) {
  char tmpl[] = "/tmp/qdfleet-append-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  AppendFile f;
  f.open(dir + "/m.csv");
  f.append("a\n");
  f.append("b\n");
  EXPECT_TRUE(f.write());
  EXPECT_FALSE(f.pending());
  EXPECT_TRUE(f.error().empty());
  f.append("c\n");
  EXPECT_TRUE(f.write());
  EXPECT_EQ(read_all(dir + "/m.csv"), "a\nb\nc\n");
  std::filesystem::remove_all(dir);
}

TEST(WriteFileAtomically, ReplacesWholeOrNotAtAll) {
  char tmpl[] = "/tmp/qdfleet-atomic-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const std::string path = dir + "/f";
  write_file_atomically(path, "first");
  write_file_atomically(path, "second");
  EXPECT_EQ(read_all(path), "second");
  // A directory in the way of the rename: the write fails, the file's place is untouched.
  std::filesystem::create_directory(dir + "/d");
  std::ofstream(dir + "/d/x") << "x";
  EXPECT_THROW(write_file_atomically(dir + "/d", "third"), OutputError);
  EXPECT_EQ(read_all(dir + "/d/x"), "x");
  EXPECT_THROW(write_file_atomically(dir + "/no/such/dir", "x"), OutputError);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 2);  // f and d only
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace qdfleet
