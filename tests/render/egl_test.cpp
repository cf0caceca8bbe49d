// EGL platform selection and its errors.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "engine/render/egl_context.h"

namespace reorient::render {
namespace {

TEST(Egl, UnknownPlatformIsAClearError) {
  try {
    EglContext::create("wayland-please");
    FAIL() << "expected EglError";
  } catch (const EglError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("wayland-please"), std::string::npos) << msg;
    EXPECT_NE(msg.find("auto, device, surfaceless or default"), std::string::npos) << msg;
  }
}

TEST(Egl, EnvironmentVariableSelectsThePlatform) {
  setenv("REORIENT_EGL_PLATFORM", "not-a-platform", 1);
  EXPECT_THROW(EglContext::create(), EglError);
  unsetenv("REORIENT_EGL_PLATFORM");
}

TEST(Egl, AutoCreatesAContextOrListsWhatWasTried) {
  try {
    auto ctx = EglContext::create();
    EXPECT_FALSE(ctx->platform().empty());
    EXPECT_NE(ctx->version().find("OpenGL ES 3"), std::string::npos) << ctx->version();
    std::printf("EGL platform %s: %s / %s\n", ctx->platform().c_str(), ctx->renderer().c_str(),
                ctx->version().c_str());
  } catch (const EglError& e) {
    EXPECT_NE(std::string(e.what()).find("tried:"), std::string::npos) << e.what();
    GTEST_SKIP() << "no EGL here: " << e.what();
  }
}

// Run in a child process with no EGL vendor library available (glvnd reads
// __EGL_VENDOR_LIBRARY_FILENAMES before the first EGL call): every platform fails and the
// message lists each attempt.
TEST(Egl, MissingEglListsEveryAttempt) {
  if (std::getenv("REORIENT_EGL_CHILD")) {
    try {
      EglContext::create();
      std::printf("CHILD-CREATED\n");
    } catch (const EglError& e) {
      std::printf("CHILD-ERROR<<%s>>\n", e.what());
    }
    return;
  }
  const std::string cmd =
      "REORIENT_EGL_CHILD=1 __EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent/vendor.json "
      "__EGL_VENDOR_LIBRARY_DIRS=/nonexistent /proc/" +
      std::to_string(getpid()) + "/exe --gtest_filter=Egl.MissingEglListsEveryAttempt 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[512];
  while (fgets(buf, sizeof buf, p)) out += buf;
  pclose(p);
  if (out.find("CHILD-CREATED") != std::string::npos)
    GTEST_SKIP() << "this EGL is not libglvnd: cannot hide the vendor library";
  ASSERT_NE(out.find("CHILD-ERROR<<"), std::string::npos) << out;
  EXPECT_NE(out.find("tried:"), std::string::npos) << out;
  EXPECT_NE(out.find("surfaceless"), std::string::npos) << out;
  EXPECT_NE(out.find("default"), std::string::npos) << out;
  std::printf("%s", out.substr(out.find("CHILD-ERROR")).c_str());
}

}  // namespace
}  // namespace reorient::render
