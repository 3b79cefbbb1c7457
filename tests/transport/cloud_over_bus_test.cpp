// A scan crosses the bus between two processes: one reads it from a file, encodes and publishes it, the
// other receives, decodes and writes it; every point must come back within the codec's error bound.
#include <gtest/gtest.h>

#include <unistd.h>

#include <string>

#include "deflash/io/point_cloud_io.hpp"
#include "deflash/synthetic/raster_scan.hpp"
#include "process.hpp"
#include "scratch_dir.hpp"

namespace deflash {
namespace {

using testing::ChildProcess;
using testing::ScratchDir;

std::string loopback_config() {
  const char* source = std::getenv("DEFLASH_SOURCE_DIR");
  return std::string("file://") + (source ? source : ".") + "/deploy/cyclonedds/loopback.xml";
}

// A domain of its own per test process, so that parallel test runs never see each other's samples.
std::string private_domain() { return std::to_string(100 + getpid() % 100); }

TEST(CloudOverTheBus, AMillionPointScanArrivesWithinTheErrorBound) {
  ScratchDir dir;
  synthetic::RasterScanOptions options;
  options.points_per_profile = 1300;
  options.profiles = 800;
  options.seed = 11;
  const PointCloud original = synthetic::raster_scan(options);
  ASSERT_GE(original.size(), 1'000'000u);
  const auto original_path = dir.path() / "original.pcd";
  const auto received_path = dir.path() / "received.pcd";
  io::write_pcd(original, original_path);

  const std::string job = "transport-test-" + std::to_string(getpid());
  const std::vector<std::string> bus = {"--job", job, "--domain", private_domain(), "--dds-config", loopback_config(),
                                        "--timeout", "120"};
  std::vector<std::string> receive = {DEFLASH_CLOUD_EXE, "receive", "--out", received_path.string()};
  receive.insert(receive.end(), bus.begin(), bus.end());
  std::vector<std::string> send = {DEFLASH_CLOUD_EXE, "send", original_path.string()};
  send.insert(send.end(), bus.begin(), bus.end());

  ChildProcess receiver(receive, dir.path() / "receive.log");
  ChildProcess sender(send, dir.path() / "send.log");
  ASSERT_EQ(sender.wait(std::chrono::minutes(3)), 0) << sender.log_text();
  ASSERT_EQ(receiver.wait(std::chrono::minutes(3)), 0) << receiver.log_text();

  const io::ReadResult received = io::read_pcd(received_path);
  // ordered_deviation also requires the same grid: the organized scan must arrive organized.
  const PointDeviation deviation = ordered_deviation(original, received.cloud);
  EXPECT_LE(deviation.max_mm, 0.005) << "worst point " << deviation.worst_index;
  EXPECT_GT(deviation.max_mm, 0.0) << "the cloud should have been quantized on the way";
  EXPECT_NE(sender.log_text().find("acknowledged"), std::string::npos) << sender.log_text();
}

}  // namespace
}  // namespace deflash
