#include "engine/render/egl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLES3/gl32.h>

#include <cstdlib>
#include <cstring>
#include <sstream>

namespace reorient::render {
namespace {

bool has_extension(const char* list, const char* name) {
  if (!list) return false;
  const std::size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n) {
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  }
  return false;
}

std::string egl_error_name(EGLint e) {
  switch (e) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE:
      return "EGL_BAD_SURFACE";
    default: {
      std::ostringstream s;
      s << "EGL error 0x" << std::hex << e;
      return s.str();
    }
  }
}

struct Candidate {
  std::string name;
  EGLDisplay display = EGL_NO_DISPLAY;
};

/// Displays of the device platform: hardware devices first, or only software ones.
std::vector<Candidate> device_displays(bool software, std::vector<std::string>* attempts) {
  std::vector<Candidate> out;
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!has_extension(client, "EGL_EXT_platform_device") ||
      !has_extension(client, "EGL_EXT_device_enumeration")) {
    if (!software)
      attempts->push_back("device: EGL_EXT_platform_device/device_enumeration missing");
    return out;
  }
  auto query_devices =
      reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  auto query_device_string = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(
      eglGetProcAddress("eglQueryDeviceStringEXT"));
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (!query_devices || !query_device_string || !get_platform_display) {
    if (!software) attempts->push_back("device: EGL device entry points not found");
    return out;
  }
  EGLDeviceEXT devices[16];
  EGLint count = 0;
  if (!query_devices(16, devices, &count) || count == 0) {
    if (!software) attempts->push_back("device: eglQueryDevicesEXT found no device");
    return out;
  }
  for (EGLint i = 0; i < count; ++i) {
    const char* ext = query_device_string(devices[i], EGL_EXTENSIONS);
    const bool is_software = has_extension(ext, "EGL_MESA_device_software");
    if (is_software != software) continue;
    Candidate c;
    c.name = std::string(software ? "device (software) #" : "device #") + std::to_string(i);
    c.display = get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
    if (c.display == EGL_NO_DISPLAY) {
      attempts->push_back(c.name + ": eglGetPlatformDisplayEXT: " + egl_error_name(eglGetError()));
      continue;
    }
    out.push_back(c);
  }
  if (out.empty() && !software) attempts->push_back("device: no hardware EGL device");
  return out;
}

std::vector<Candidate> surfaceless_display(std::vector<std::string>* attempts) {
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!has_extension(client, "EGL_MESA_platform_surfaceless")) {
    attempts->push_back("surfaceless: EGL_MESA_platform_surfaceless missing");
    return {};
  }
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (!get_platform_display) {
    attempts->push_back("surfaceless: eglGetPlatformDisplayEXT not found");
    return {};
  }
  EGLDisplay d = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (d == EGL_NO_DISPLAY) {
    attempts->push_back("surfaceless: eglGetPlatformDisplayEXT: " + egl_error_name(eglGetError()));
    return {};
  }
  return {{"surfaceless", d}};
}

std::vector<Candidate> default_display(std::vector<std::string>* attempts) {
  EGLDisplay d = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  if (d == EGL_NO_DISPLAY) {
    attempts->push_back("default: eglGetDisplay: " + egl_error_name(eglGetError()));
    return {};
  }
  return {{"default", d}};
}

}  // namespace

std::unique_ptr<EglContext> EglContext::create(const std::string& requested) {
  std::string platform = requested;
  if (platform.empty()) {
    const char* env = std::getenv("REORIENT_EGL_PLATFORM");
    platform = env && *env ? env : "auto";
  }
  if (platform != "auto" && platform != "device" && platform != "surfaceless" &&
      platform != "default") {
    throw EglError("EGL: unknown platform \"" + platform +
                   "\" (REORIENT_EGL_PLATFORM must be auto, device, surfaceless or default)");
  }
  std::vector<std::string> attempts;
  std::vector<Candidate> candidates;
  auto add = [&](std::vector<Candidate> c) {
    candidates.insert(candidates.end(), c.begin(), c.end());
  };
  if (platform == "auto" || platform == "device") add(device_displays(false, &attempts));
  if (platform == "auto" || platform == "surfaceless") add(surfaceless_display(&attempts));
  if (platform == "auto" || platform == "device") add(device_displays(true, &attempts));
  if (platform == "auto" || platform == "default") add(default_display(&attempts));

  for (const Candidate& c : candidates) {
    EGLint major = 0, minor = 0;
    if (!eglInitialize(c.display, &major, &minor)) {
      attempts.push_back(c.name + ": eglInitialize: " + egl_error_name(eglGetError()));
      continue;
    }
    const char* dext = eglQueryString(c.display, EGL_EXTENSIONS);
    const bool surfaceless = has_extension(dext, "EGL_KHR_surfaceless_context");
    const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE,
                                     EGL_OPENGL_ES3_BIT,
                                     EGL_SURFACE_TYPE,
                                     surfaceless ? 0 : EGL_PBUFFER_BIT,
                                     EGL_RED_SIZE,
                                     8,
                                     EGL_GREEN_SIZE,
                                     8,
                                     EGL_BLUE_SIZE,
                                     8,
                                     EGL_NONE};
    EGLConfig config;
    EGLint num = 0;
    if (!eglChooseConfig(c.display, config_attribs, &config, 1, &num) || num == 0) {
      attempts.push_back(c.name + ": no GLES 3 EGL config (" + egl_error_name(eglGetError()) + ")");
      continue;
    }
    if (!eglBindAPI(EGL_OPENGL_ES_API)) {
      attempts.push_back(c.name + ": eglBindAPI(GLES): " + egl_error_name(eglGetError()));
      continue;
    }
    const EGLint ctx_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 2,
                                  EGL_NONE};
    EGLContext ctx = eglCreateContext(c.display, config, EGL_NO_CONTEXT, ctx_attribs);
    if (ctx == EGL_NO_CONTEXT) {
      attempts.push_back(c.name + ": eglCreateContext(GLES 3.2): " + egl_error_name(eglGetError()));
      continue;
    }
    EGLSurface surface = EGL_NO_SURFACE;
    if (!surfaceless) {
      const EGLint pb[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
      surface = eglCreatePbufferSurface(c.display, config, pb);
    }
    if (!eglMakeCurrent(c.display, surface, surface, ctx)) {
      attempts.push_back(c.name + ": eglMakeCurrent: " + egl_error_name(eglGetError()));
      if (surface != EGL_NO_SURFACE) eglDestroySurface(c.display, surface);
      eglDestroyContext(c.display, ctx);
      continue;
    }
    std::unique_ptr<EglContext> out(new EglContext());
    out->display_ = c.display;
    out->context_ = ctx;
    out->surface_ = surface;
    out->platform_ = c.name;
    auto str = [](GLenum e) {
      const GLubyte* s = glGetString(e);
      return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
    };
    out->vendor_ = str(GL_VENDOR);
    out->renderer_ = str(GL_RENDERER);
    out->version_ = str(GL_VERSION);
    out->attempts_ = attempts;
    return out;
  }
  std::string msg = "EGL: no headless OpenGL ES 3.2 context could be created (platform \"" +
                    platform + "\"); tried:";
  if (attempts.empty()) attempts.push_back("nothing to try");
  for (const auto& a : attempts) msg += "\n  - " + a;
  msg +=
      "\n(install Mesa's libegl-mesa0 + libgl1-mesa-dri, or an NVIDIA driver with EGL; "
      "REORIENT_EGL_PLATFORM=auto|device|surfaceless|default picks one)";
  throw EglError(msg);
}

void EglContext::make_current() {
  if (!eglMakeCurrent(display_, surface_, surface_, context_))
    throw EglError("EGL: eglMakeCurrent: " + egl_error_name(eglGetError()));
}

EglContext::~EglContext() {
  if (!display_) return;
  eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  if (surface_) eglDestroySurface(display_, surface_);
  if (context_) eglDestroyContext(display_, context_);
  // No eglTerminate: displays are per-process singletons that other contexts may share.
}

}  // namespace reorient::render
