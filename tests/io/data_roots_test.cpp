// The data-root check: which names a job may read, and that what is opened is what was checked.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <unistd.h>

#include <fstream>
#include <iterator>
#include <string>

#include "deflash/core/error.hpp"
#include "deflash/io/data_roots.hpp"
#include "error_of.hpp"
#include "scratch_dir.hpp"

namespace deflash::io {
namespace {

namespace fs = std::filesystem;
using deflash::testing::error_of;
using deflash::testing::ScratchDir;

void write(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

std::string read_all(const fs::path& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// dir/root (the data root) with root/scans/a.ply and dir/outside/secret.ply beside it.
struct Roots {
  ScratchDir dir;
  fs::path root = fs::canonical(dir.path()) / "root";
  fs::path outside = fs::canonical(dir.path()) / "outside";
  Roots() {
    write(root / "scans" / "a.ply", "inside");
    write(outside / "secret.ply", "secret");
  }
  std::vector<fs::path> roots() const { return {root}; }
};

TEST(DataRoots, AbsoluteAndRelativeNamesInsideAreResolved) {
  Roots t;
  EXPECT_EQ(resolve_inside((t.root / "scans" / "a.ply").string(), t.roots(), "scan file"), t.root / "scans" / "a.ply");
  EXPECT_EQ(resolve_inside("scans/a.ply", t.roots(), "scan file"), t.root / "scans" / "a.ply");
  EXPECT_EQ(resolve_inside("scans/./../scans/a.ply", t.roots(), "scan file"), t.root / "scans" / "a.ply");
}

TEST(DataRoots, ARelativeNameIsLookedUpInEachRootInTurn) {
  Roots t;
  const fs::path second = fs::canonical(t.dir.path()) / "second";
  write(second / "b.ply", "b");
  EXPECT_EQ(resolve_inside("b.ply", {t.root, second}, "scan file"), second / "b.ply");
  EXPECT_TRUE(contains(error_of([&] { resolve_inside("c.ply", {t.root, second}, "scan file"); }), "does not exist"));
}

TEST(DataRoots, DotDotOutOfTheRootIsRefused) {
  Roots t;
  for (const std::string& location : {std::string("../outside/secret.ply"), std::string("scans/../../outside/secret.ply"),
                                      (t.root / ".." / "outside" / "secret.ply").string(),
                                      (t.outside / "secret.ply").string(), std::string("/etc/passwd")}) {
    const std::string error = error_of([&] { resolve_inside(location, t.roots(), "scan file"); });
    EXPECT_TRUE(contains(error, "scan file '" + location + "' is outside the data roots")) << error;
  }
  // The root itself, and a sibling whose name starts like the root's, are not inside it.
  write(fs::path(t.root.string() + "2") / "x.ply", "x");
  EXPECT_TRUE(contains(error_of([&] { resolve_inside((t.root.string() + "2/x.ply"), t.roots(), "scan file"); }),
                       "outside the data roots"));
  EXPECT_TRUE(contains(error_of([&] { resolve_inside(t.root.string(), t.roots(), "scan file"); }), "outside"));
}

TEST(DataRoots, ALinkFromInsideToOutsideIsRefusedALinkWithinIsFollowed) {
  Roots t;
  fs::create_symlink(t.outside / "secret.ply", t.root / "leak.ply");
  fs::create_directory_symlink(t.outside, t.root / "leakdir");
  fs::create_symlink(t.root / "scans" / "a.ply", t.root / "alias.ply");
  EXPECT_TRUE(contains(error_of([&] { resolve_inside("leak.ply", t.roots(), "scan file"); }), "outside the data roots"));
  EXPECT_TRUE(contains(error_of([&] { resolve_inside("leakdir/secret.ply", t.roots(), "scan file"); }), "outside"));
  EXPECT_EQ(resolve_inside("alias.ply", t.roots(), "scan file"), t.root / "scans" / "a.ply");
}

TEST(DataRoots, ALinkFromOutsideIntoARootIsFollowed) {
  Roots t;
  fs::create_symlink(t.root / "scans" / "a.ply", t.outside / "door.ply");
  EXPECT_EQ(resolve_inside((t.outside / "door.ply").string(), t.roots(), "scan file"), t.root / "scans" / "a.ply");
}

TEST(DataRoots, ARootThatIsItselfALinkWorksAndIsNoWayOut) {
  Roots t;
  const fs::path link_root = fs::canonical(t.dir.path()) / "root-link";
  fs::create_directory_symlink(t.root, link_root);
  EXPECT_EQ(resolve_inside("scans/a.ply", {link_root}, "scan file"), t.root / "scans" / "a.ply");
  EXPECT_EQ(resolve_inside((link_root / "scans" / "a.ply").string(), {link_root}, "scan file"), t.root / "scans" / "a.ply");
  EXPECT_TRUE(contains(error_of([&] { resolve_inside("../outside/secret.ply", {link_root}, "scan file"); }),
                       "outside the data roots"));
  EXPECT_EQ(read_all(open_inside("scans/a.ply", {link_root}, "scan file").descriptor_path()), "inside");
}

TEST(DataRoots, NoRootsOrNoNameIsAnError) {
  EXPECT_TRUE(contains(error_of([] { resolve_inside("a.ply", {}, "scan file"); }), "no data roots are configured"));
  Roots t;
  EXPECT_TRUE(contains(error_of([&] { resolve_inside("", t.roots(), "scan file"); }), "scan file: no file named"));
  EXPECT_TRUE(contains(error_of([&] { resolve_inside("scans", t.roots(), "scan file"); }), "no regular file"));
}

TEST(DataRoots, OpenInsideReadsTheFileThatWasChecked) {
  Roots t;
  const FileInside file = open_inside("scans/a.ply", t.roots(), "scan file");
  EXPECT_EQ(file.path(), t.root / "scans" / "a.ply");
  // Renamed and replaced after the open: the descriptor still reads the checked file.
  fs::rename(t.root / "scans" / "a.ply", t.root / "scans" / "old.ply");
  fs::create_symlink(t.outside / "secret.ply", t.root / "scans" / "a.ply");
  EXPECT_EQ(read_all(file.descriptor_path()), "inside");
}

TEST(DataRoots, AFileReplacedByALinkBetweenCheckAndOpenIsRefused) {
  Roots t;
  const fs::path resolved = resolve_inside("scans/a.ply", t.roots(), "scan file");
  fs::remove(resolved);
  fs::create_symlink(t.outside / "secret.ply", resolved);
  EXPECT_TRUE(contains(error_of([&] { open_resolved_inside(resolved, t.roots(), "scan file"); }),
                       "replaced by a symbolic link"));
}

TEST(DataRoots, ADirectoryReplacedByALinkBetweenCheckAndOpenIsRefused) {
  Roots t;
  write(t.outside / "a.ply", "secret");
  const fs::path resolved = resolve_inside("scans/a.ply", t.roots(), "scan file");
  fs::rename(t.root / "scans", t.root / "scans-old");
  fs::create_directory_symlink(t.outside, t.root / "scans");
  const std::string error = error_of([&] { open_resolved_inside(resolved, t.roots(), "scan file"); });
  EXPECT_TRUE(contains(error, "the file opened is " + (t.outside / "a.ply").string() + ", outside the data roots"))
      << error;
}

TEST(DataRoots, TheDescriptorIsClosedWithTheFile) {
  Roots t;
  int fd = -1;
  {
    const FileInside file = open_inside("scans/a.ply", t.roots(), "scan file");
    fd = file.fd();
    ASSERT_GE(fd, 0);
  }
  EXPECT_EQ(::fcntl(fd, F_GETFD), -1);
}

}  // namespace
}  // namespace deflash::io
