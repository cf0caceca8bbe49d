#include "engine/jobs/run_dir.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "engine/core/fs.h"

namespace reorient {
namespace {

TEST(RunDir, WritesSpecMetricsSummaryAndSnapshots) {
  const auto dir = std::filesystem::temp_directory_path() / "reorient_run_dir_test";
  std::filesystem::remove_all(dir);
  JobSpec spec;
  spec.kind = "toy";
  spec.config = json{{"a", 1}};
  {
    RunDirContext ctx(dir, spec, {});
    ctx.metric(0, "loss", 1.5);
    ctx.metric(1, "loss,weird", 0.25);
    ctx.progress(0.5, "half");
    ctx.log("hello");
    Snapshot s;
    s.kind = Snapshot::Kind::kFrame;
    s.name = "view/../x";
    s.mime = "image/png";
    s.bytes = "PNGDATA";
    ctx.snapshot(s);
    ctx.summary(json{{"final_loss", 0.25}});
    EXPECT_FALSE(ctx.should_stop());
    ctx.finish("succeeded");
  }
  EXPECT_EQ(json::parse(read_file(dir / "spec.json"))["config"]["a"], 1);
  const std::string csv = read_file(dir / "metrics.csv");
  EXPECT_EQ(csv.rfind("step,name,value,wall_time\n0,loss,1.5,", 0), 0u) << csv;
  EXPECT_NE(csv.find("\n1,loss_weird,0.25,"), std::string::npos) << csv;
  const json sum = json::parse(read_file(dir / "summary.json"));
  EXPECT_EQ(sum["status"], "succeeded");
  EXPECT_EQ(sum["final_loss"], 0.25);
  EXPECT_EQ(read_file(dir / "artifacts/snapshots/view____x.png"), "PNGDATA");
  EXPECT_EQ(read_file(dir / "log.txt"), "hello\n");
  std::filesystem::remove_all(dir);
}

TEST(RunDir, StopRequestIsVisible) {
  const auto dir = std::filesystem::temp_directory_path() / "reorient_run_dir_stop";
  JobSpec spec;
  spec.kind = "toy";
  RunDirContext ctx(dir, spec, {});
  RunDirContext::request_stop();
  EXPECT_TRUE(ctx.should_stop());
  RunDirContext::reset_stop();
  EXPECT_FALSE(ctx.should_stop());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace reorient
