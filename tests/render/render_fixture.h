// Shared by the render tests: one EGL context per test binary; tests skip (with the reason)
// when this machine cannot create one.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "engine/render/egl_context.h"
#include "engine/render/renderer.h"

namespace reorient::render::testing {

struct SharedGl {
  std::unique_ptr<EglContext> context;
  std::unique_ptr<Renderer> renderer;
  std::string error;
};

inline SharedGl& shared_gl() {
  static SharedGl gl = [] {
    SharedGl g;
    try {
      g.context = EglContext::create();
      g.renderer = std::make_unique<Renderer>(g.context.get());
    } catch (const EglError& e) {
      g.error = e.what();
    }
    return g;
  }();
  return gl;
}

/// The shared renderer, or GTEST_SKIP from the calling test when there is no EGL.
#define REORIENT_RENDERER_OR_SKIP(var)                                          \
  auto& var##_gl = ::reorient::render::testing::shared_gl();                    \
  if (!var##_gl.renderer) GTEST_SKIP() << "no EGL display: " << var##_gl.error; \
  ::reorient::render::Renderer& var = *var##_gl.renderer

}  // namespace reorient::render::testing
