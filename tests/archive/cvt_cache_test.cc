// The CVT cache: loaded centroids are the computed ones bit for bit; other inputs get other
// files; a damaged file is recomputed and repaired; an unwritable directory only warns.
#include "master/archive/cvt_cache.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace qdfleet {
namespace {

namespace fs = std::filesystem;

const Eigen::VectorXd kLower = Eigen::VectorXd::Constant(2, -1.0), kUpper = Eigen::VectorXd::Constant(2, 1.0);

struct TempDir {
  fs::path path;
  TempDir() : path(fs::temp_directory_path() / ("cvt_cache_test." + std::to_string(::getpid()))) {
    fs::remove_all(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

TEST(CvtCache, ASecondSetUpLoadsTheCentroidsBitForBit) {
  TempDir dir;
  const CvtLocator direct(64, 3000, 50, kLower, kUpper, 7);
  const CvtCacheResult first = cached_cvt((dir.path / "sub").string(), 64, 3000, 50, kLower, kUpper, 7);
  EXPECT_FALSE(first.loaded);
  EXPECT_EQ(first.warning, "");
  EXPECT_TRUE(fs::exists(first.file)) << first.file;
  const CvtCacheResult second = cached_cvt((dir.path / "sub").string(), 64, 3000, 50, kLower, kUpper, 7);
  EXPECT_TRUE(second.loaded);
  EXPECT_EQ(second.warning, "");
  ASSERT_EQ(second.locator->centroids().cols(), 64);
  EXPECT_TRUE((second.locator->centroids().array() == direct.centroids().array()).all());
  EXPECT_TRUE((first.locator->centroids().array() == direct.centroids().array()).all());
}

TEST(CvtCache, EveryInputThatShapesTheCentroidsNamesItsOwnFile) {
  TempDir dir;
  const std::string d = dir.path.string();
  const std::string base = cached_cvt(d, 16, 500, 20, kLower, kUpper, 7).file;
  const Eigen::VectorXd wider = Eigen::VectorXd::Constant(2, 1.5);
  for (const CvtCacheResult& other : {cached_cvt(d, 17, 500, 20, kLower, kUpper, 7),
                                      cached_cvt(d, 16, 501, 20, kLower, kUpper, 7),
                                      cached_cvt(d, 16, 500, 21, kLower, kUpper, 7),
                                      cached_cvt(d, 16, 500, 20, kLower, wider, 7),
                                      cached_cvt(d, 16, 500, 20, kLower, kUpper, 8)}) {
    EXPECT_FALSE(other.loaded);
    EXPECT_NE(other.file, base);
  }
  EXPECT_TRUE(cached_cvt(d, 16, 500, 20, kLower, kUpper, 7).loaded);
}

TEST(CvtCache, ADamagedFileIsComputedAgainAndRepaired) {
  TempDir dir;
  const std::string d = dir.path.string();
  const CvtCacheResult first = cached_cvt(d, 16, 500, 20, kLower, kUpper, 7);
  {
    std::fstream f(first.file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(-40, std::ios::end);
    const char c = static_cast<char>(f.get());
    f.seekp(-40, std::ios::end);
    f.put(static_cast<char>(c ^ 0x55));  // a centroid byte
  }
  const CvtCacheResult damaged = cached_cvt(d, 16, 500, 20, kLower, kUpper, 7);
  EXPECT_FALSE(damaged.loaded);
  EXPECT_NE(damaged.warning.find("checksum"), std::string::npos) << damaged.warning;
  EXPECT_TRUE((damaged.locator->centroids().array() == first.locator->centroids().array()).all());
  fs::resize_file(first.file, 10);
  const CvtCacheResult truncated = cached_cvt(d, 16, 500, 20, kLower, kUpper, 7);
  EXPECT_FALSE(truncated.loaded);
  EXPECT_NE(truncated.warning.find("bytes"), std::string::npos) << truncated.warning;
  const CvtCacheResult repaired = cached_cvt(d, 16, 500, 20, kLower, kUpper, 7);
  EXPECT_TRUE(repaired.loaded);
  EXPECT_EQ(repaired.warning, "");
}

TEST(CvtCache, AnUnwritableDirectoryOnlyWarns) {
  TempDir dir;
  fs::create_directories(dir.path);
  std::ofstream(dir.path / "file") << "not a directory";
  const CvtCacheResult r = cached_cvt((dir.path / "file" / "cache").string(), 16, 500, 20, kLower, kUpper, 7);
  EXPECT_FALSE(r.loaded);
  EXPECT_NE(r.warning.find("CVT cache not written"), std::string::npos) << r.warning;
  const CvtLocator direct(16, 500, 20, kLower, kUpper, 7);
  EXPECT_TRUE((r.locator->centroids().array() == direct.centroids().array()).all());
}

}  // namespace
}  // namespace qdfleet
