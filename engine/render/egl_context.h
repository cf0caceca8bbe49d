// A headless OpenGL ES 3.2 context through EGL: no window system, no display server.
//
// Platform choice (the EGL "display" the context lives on), in order, unless overridden:
//   1. the EGL device platform (EGL_EXT_platform_device) on a hardware device (NVIDIA and other
//      GPU drivers; Mesa's software device, EGL_MESA_device_software, is skipped here),
//   2. Mesa's surfaceless platform (EGL_MESA_platform_surfaceless; llvmpipe on CPU machines),
//   3. the EGL device platform on any device, software included,
//   4. eglGetDisplay(EGL_DEFAULT_DISPLAY).
// The environment variable REORIENT_EGL_PLATFORM = auto | device | surfaceless | default forces
// one platform (auto = the order above). Any other value is an error. When no platform yields a
// context, EglError lists every attempt and why it failed.
//
// API: OpenGL ES 3.2 (GLSL ES 3.20) -- what both Mesa and NVIDIA give headless; rendering goes to
// framebuffer objects, the context is made current without a surface (EGL_KHR_surfaceless_context)
// or, where that is missing, with a 1x1 pbuffer. A context is current on the thread that created
// it; use it (and everything built on it) from that thread only.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace reorient::render {

/// Thrown when no EGL display or context can be created; what() lists what was tried.
struct EglError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class EglContext {
 public:
  /// Creates and makes current a GLES 3.2 context. Throws EglError.
  /// `platform`: "" reads REORIENT_EGL_PLATFORM (unset/empty = "auto").
  static std::unique_ptr<EglContext> create(const std::string& platform = "");
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  /// Makes this context current on the calling thread again (throws EglError on failure).
  void make_current();

  /// "surfaceless", "device", "device (software)" or "default".
  const std::string& platform() const { return platform_; }
  /// GL_VENDOR / GL_RENDERER / GL_VERSION strings.
  const std::string& vendor() const { return vendor_; }
  const std::string& renderer() const { return renderer_; }
  const std::string& version() const { return version_; }
  /// The attempts made before this one succeeded (empty when the first worked).
  const std::vector<std::string>& attempts() const { return attempts_; }

 private:
  EglContext() = default;
  void* display_ = nullptr;
  void* context_ = nullptr;
  void* surface_ = nullptr;
  std::string platform_, vendor_, renderer_, version_;
  std::vector<std::string> attempts_;
};

}  // namespace reorient::render
