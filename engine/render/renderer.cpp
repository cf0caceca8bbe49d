#include "engine/render/renderer.h"

#include "engine/core/timer.h"
#include "engine/geometry/mesh_simplify.h"

#include <GLES3/gl32.h>

#include <stdexcept>
#include <string>

namespace reorient::render {
namespace {

const char* kVertexShader = R"(#version 320 es
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_color;
layout(location = 2) in vec3 a_uvt;  // u, v, 1 when the corner is textured
layout(location = 3) in float a_part;  // index into u_parts (0 for a plain mesh)
uniform mat4 u_model;
uniform mat4 u_parts[32];  // Renderer::kMaxParts; u_parts[0] is the identity for plain meshes
uniform mat4 u_view;
uniform mat4 u_proj;
out vec3 v_cam;
out vec3 v_color;
out vec3 v_uvt;
void main() {
  vec4 cam = u_view * (u_model * (u_parts[int(a_part)] * vec4(a_pos, 1.0)));
  v_cam = cam.xyz;
  v_color = a_color;
  v_uvt = a_uvt;
  gl_Position = u_proj * cam;
}
)";

const char* kFragmentShader = R"(#version 320 es
precision highp float;
in vec3 v_cam;
in vec3 v_color;
in vec3 v_uvt;
uniform sampler2D u_tex;
uniform float u_segment;  // id / 255
uniform int u_lit;
uniform float u_ambient;
uniform float u_diffuse;
layout(location = 0) out vec4 o_color;
layout(location = 1) out float o_depth;
void main() {
  // OBJ convention: v = 0 is the bottom row; the texture was uploaded top row first.
  vec3 c = v_uvt.z > 0.5 ? texture(u_tex, vec2(v_uvt.x, 1.0 - v_uvt.y)).rgb : v_color;
  if (u_lit != 0) {
    vec3 n = normalize(cross(dFdx(v_cam), dFdy(v_cam)));
    float lambert = abs(dot(n, normalize(-v_cam)));
    c *= u_ambient + u_diffuse * lambert;
  }
  o_color = vec4(c, u_segment);
  o_depth = v_cam.z;
}
)";

unsigned compile(GLenum type, const char* src) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("render: shader compilation failed: ") + log);
  }
  return s;
}

void check_gl(const char* what) {
  const GLenum e = glGetError();
  if (e != GL_NO_ERROR)
    throw std::runtime_error(std::string("render: GL error 0x") + std::to_string(e) + " in " +
                             what);
}


}  // namespace

struct Renderer::GpuMesh {
  struct Buffer {
    GLuint vao = 0, vbo = 0;
    GLsizei vertices = 0;
  };
  Buffer full;    ///< the mesh as given: frames for people
  Buffer sensor;  ///< its level of detail for the sensor cameras (vao 0: the full mesh)
  GLuint texture = 0;
  std::size_t sensor_faces = 0;
  int parts = 0;  ///< 0: a plain mesh; otherwise the number of parts (add_parts)
  const Buffer& for_sensor() const { return sensor.vao ? sensor : full; }
};

struct Renderer::Target {
  GLuint fbo = 0, color = 0, depth_m = 0, depth_buffer = 0;
  int width = 0, height = 0;
  void resize(int w, int h) {
    if (w == width && h == height) return;
    release();
    width = w;
    height = h;
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glGenRenderbuffers(1, &color);
    glBindRenderbuffer(GL_RENDERBUFFER, color);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, w, h);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color);
    glGenRenderbuffers(1, &depth_m);
    glBindRenderbuffer(GL_RENDERBUFFER, depth_m);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_R32F, w, h);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_RENDERBUFFER, depth_m);
    glGenRenderbuffers(1, &depth_buffer);
    glBindRenderbuffer(GL_RENDERBUFFER, depth_buffer);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, w, h);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_buffer);
    const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    if (status != GL_FRAMEBUFFER_COMPLETE)
      throw std::runtime_error("render: framebuffer " + std::to_string(w) + "x" +
                               std::to_string(h) + " incomplete (status 0x" +
                               std::to_string(status) +
                               "; an R32F colour attachment needs EXT_color_buffer_float)");
  }
  void release() {
    if (fbo) glDeleteFramebuffers(1, &fbo);
    GLuint rb[3] = {color, depth_m, depth_buffer};
    if (color) glDeleteRenderbuffers(3, rb);
    fbo = color = depth_m = depth_buffer = 0;
    width = height = 0;
  }
};

Renderer::Renderer(EglContext* context, const RendererOptions& options)
    : context_(context), options_(options), sensor_target_(new Target), frame_target_(new Target) {
  if (!context_) throw std::invalid_argument("Renderer: null EGL context");
  if (!(options_.sensor_lod_error_m >= 0))
    throw std::invalid_argument("Renderer: sensor_lod_error_m must be >= 0 (metres; 0 = off)");
  context_->make_current();
  const GLuint vs = compile(GL_VERTEX_SHADER, kVertexShader);
  const GLuint fs = compile(GL_FRAGMENT_SHADER, kFragmentShader);
  program_ = glCreateProgram();
  glAttachShader(program_, vs);
  glAttachShader(program_, fs);
  glLinkProgram(program_);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(program_, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetProgramInfoLog(program_, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("render: program link failed: ") + log);
  }
  const std::uint8_t white[4] = {255, 255, 255, 255};
  glGenTextures(1, &white_texture_);
  glBindTexture(GL_TEXTURE_2D, white_texture_);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, 1, 1, 0, GL_RGBA, GL_UNSIGNED_BYTE, white);
  GLint dims[2] = {0, 0};
  glGetIntegerv(GL_MAX_VIEWPORT_DIMS, dims);
  GLint rb = 0;
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &rb);
  max_fb_size_ = std::min({dims[0], dims[1], rb});
  glDisable(GL_CULL_FACE);  // the projection mirrors y; meshes need not be closed either
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_BLEND);
  check_gl("Renderer()");
}

Renderer::~Renderer() {
  for (auto& m : meshes_) {
    for (GpuMesh::Buffer* b : {&m->full, &m->sensor}) {
      if (!b->vao) continue;
      glDeleteBuffers(1, &b->vbo);
      glDeleteVertexArrays(1, &b->vao);
    }
    if (m->texture) glDeleteTextures(1, &m->texture);
  }
  sensor_target_->release();
  frame_target_->release();
  if (white_texture_) glDeleteTextures(1, &white_texture_);
  if (program_) glDeleteProgram(program_);
}

namespace {

// De-indexed: 3 corners per face, each pos(3) colour(3) uv+flag(3) part(1), so per-face
// colours and per-corner uvs need no vertex splitting logic. Part p of `parts` gets index p.
constexpr int kFloatsPerCorner = 10;
void upload(const std::vector<const Mesh*>& parts, GLuint* vao, GLuint* vbo, GLsizei* vertices) {
  std::vector<float> data;
  std::size_t faces = 0;
  for (const Mesh* m : parts) faces += m->faces.size();
  data.reserve(faces * 3 * kFloatsPerCorner);
  for (std::size_t part = 0; part < parts.size(); ++part) {
    const Mesh& mesh = *parts[part];
    const bool textured = mesh.texture && !mesh.face_uvs.empty();
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
      const Eigen::Vector3i& face = mesh.faces[f];
      const bool tex = textured && mesh.face_uvs[f][0] >= 0;
      for (int c = 0; c < 3; ++c) {
        const Eigen::Vector3f& p = mesh.vertices[face[c]];
        Eigen::Vector3f col = mesh.default_color;
        if (!mesh.vertex_colors.empty())
          col = mesh.vertex_colors[face[c]];
        else if (!mesh.face_colors.empty())
          col = mesh.face_colors[f];
        Eigen::Vector2f uv(0, 0);
        if (tex) uv = mesh.uvs[mesh.face_uvs[f][c]];
        const float corner[kFloatsPerCorner] = {
            p.x(), p.y(), p.z(), col.x(), col.y(), col.z(), uv.x(), uv.y(), tex ? 1.f : 0.f,
            static_cast<float>(part)};
        data.insert(data.end(), corner, corner + kFloatsPerCorner);
      }
    }
  }
  *vertices = static_cast<GLsizei>(faces * 3);
  glGenVertexArrays(1, vao);
  glBindVertexArray(*vao);
  glGenBuffers(1, vbo);
  glBindBuffer(GL_ARRAY_BUFFER, *vbo);
  glBufferData(GL_ARRAY_BUFFER, data.size() * sizeof(float), data.data(), GL_STATIC_DRAW);
  for (int a = 0; a < 4; ++a) {
    glEnableVertexAttribArray(a);
    glVertexAttribPointer(
        a, a < 3 ? 3 : 1, GL_FLOAT, GL_FALSE, kFloatsPerCorner * sizeof(float),
        reinterpret_cast<const void*>(static_cast<std::size_t>(a) * 3 * sizeof(float)));
  }
  glBindVertexArray(0);
}

// The sensor level of detail of `mesh`, or null when it would not save a good share of the
// triangles (or is off, or the mesh is textured).
std::unique_ptr<Mesh> sensor_lod(const Mesh& mesh, double error_m) {
  if (!(error_m > 0) || (mesh.texture && !mesh.face_uvs.empty())) return nullptr;
  SimplifyOptions lod;
  lod.max_error = error_m;
  auto coarse = std::make_unique<Mesh>(simplify(mesh, lod));
  if (coarse->faces.empty() || coarse->faces.size() >= mesh.faces.size() * 9 / 10) return nullptr;
  return coarse;
}

}  // namespace

int Renderer::add_mesh(const Mesh& mesh) {
  mesh.check();
  if (mesh.faces.empty()) throw std::invalid_argument("Renderer::add_mesh: mesh has no faces");
  const bool textured = mesh.texture && !mesh.face_uvs.empty();
  auto m = std::make_unique<GpuMesh>();
  upload({&mesh}, &m->full.vao, &m->full.vbo, &m->full.vertices);
  m->sensor_faces = mesh.faces.size();
  if (const auto coarse = sensor_lod(mesh, options_.sensor_lod_error_m)) {
    upload({coarse.get()}, &m->sensor.vao, &m->sensor.vbo, &m->sensor.vertices);
    m->sensor_faces = coarse->faces.size();
  }
  if (textured) {
    const Texture& t = *mesh.texture;
    glGenTextures(1, &m->texture);
    glBindTexture(GL_TEXTURE_2D, m->texture);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, t.width, t.height, 0, GL_RGB, GL_UNSIGNED_BYTE,
                 t.rgb.data());
    // Bilinear, no mipmaps, repeat: the same lookup as Texture::sample.
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
  }
  check_gl("add_mesh");
  meshes_.push_back(std::move(m));
  return static_cast<int>(meshes_.size()) - 1;
}

int Renderer::add_parts(const std::vector<Mesh>& parts) {
  if (parts.empty()) throw std::invalid_argument("Renderer::add_parts: no parts");
  if (static_cast<int>(parts.size()) > kMaxParts)
    throw std::invalid_argument("Renderer::add_parts: " + std::to_string(parts.size()) +
                                " parts, at most " + std::to_string(kMaxParts));
  std::vector<const Mesh*> full, sensor;
  std::vector<std::unique_ptr<Mesh>> coarse;
  bool any_coarser = false;
  std::size_t sensor_faces = 0;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    parts[i].check();
    if (parts[i].texture && !parts[i].face_uvs.empty())
      throw std::invalid_argument("Renderer::add_parts: part " + std::to_string(i) +
                                  " is textured (parts are drawn without textures)");
    full.push_back(&parts[i]);
    coarse.push_back(sensor_lod(parts[i], options_.sensor_lod_error_m));
    any_coarser = any_coarser || coarse.back();
    sensor.push_back(coarse.back() ? coarse.back().get() : &parts[i]);
    sensor_faces += sensor.back()->faces.size();
  }
  auto m = std::make_unique<GpuMesh>();
  m->parts = static_cast<int>(parts.size());
  upload(full, &m->full.vao, &m->full.vbo, &m->full.vertices);
  if (m->full.vertices == 0) throw std::invalid_argument("Renderer::add_parts: no faces");
  if (any_coarser) upload(sensor, &m->sensor.vao, &m->sensor.vbo, &m->sensor.vertices);
  m->sensor_faces = sensor_faces;
  check_gl("add_parts");
  meshes_.push_back(std::move(m));
  return static_cast<int>(meshes_.size()) - 1;
}

void Renderer::check_instances(const char* what, const SceneInstances& scene) const {
  for (const Instance& i : scene) {
    if (i.mesh < 0 || i.mesh >= num_meshes())
      throw std::invalid_argument(std::string(what) + ": unknown mesh id " +
                                  std::to_string(i.mesh));
    const int parts = meshes_[i.mesh]->parts;
    if (static_cast<int>(i.part_poses.size()) != parts)
      throw std::invalid_argument(std::string(what) + ": mesh " + std::to_string(i.mesh) +
                                  " has " + std::to_string(parts) + " parts but the instance " +
                                  std::to_string(i.part_poses.size()) + " part poses");
  }
}

std::size_t Renderer::sensor_faces(int id) const {
  if (id < 0 || id >= num_meshes())
    throw std::invalid_argument("Renderer::sensor_faces: unknown mesh id " + std::to_string(id));
  return meshes_[id]->sensor_faces;
}

void Renderer::draw_tiles(Target* target, const std::vector<Camera>& cameras,
                          const std::vector<SceneInstances>& envs, int cols, bool lit,
                          const Eigen::Vector3f& clear, const FrameStyle& style) {
  const int w = cameras[0].intrinsics.width, h = cameras[0].intrinsics.height;
  glBindFramebuffer(GL_FRAMEBUFFER, target->fbo);
  const GLenum bufs[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
  glDrawBuffers(2, bufs);
  glViewport(0, 0, target->width, target->height);
  const float clear_color[4] = {clear.x(), clear.y(), clear.z(), 0.f};
  const float clear_depth_m[4] = {0.f, 0.f, 0.f, 0.f};
  const float one = 1.f;
  glClearBufferfv(GL_COLOR, 0, clear_color);
  glClearBufferfv(GL_COLOR, 1, clear_depth_m);
  glClearBufferfv(GL_DEPTH, 0, &one);
  glUseProgram(program_);
  const GLint loc_model = glGetUniformLocation(program_, "u_model");
  const GLint loc_view = glGetUniformLocation(program_, "u_view");
  const GLint loc_proj = glGetUniformLocation(program_, "u_proj");
  const GLint loc_segment = glGetUniformLocation(program_, "u_segment");
  const GLint loc_parts = glGetUniformLocation(program_, "u_parts");
  const Eigen::Matrix4f identity = Eigen::Matrix4f::Identity();
  glUniformMatrix4fv(loc_parts, 1, GL_FALSE, identity.data());
  bool parts_set = false;  // u_parts[0] holds a part pose, not the identity
  std::vector<float> part_matrices;
  glUniform1i(glGetUniformLocation(program_, "u_tex"), 0);
  glUniform1i(glGetUniformLocation(program_, "u_lit"), lit ? 1 : 0);
  glUniform1f(glGetUniformLocation(program_, "u_ambient"), style.ambient);
  glUniform1f(glGetUniformLocation(program_, "u_diffuse"), style.diffuse);
  glActiveTexture(GL_TEXTURE0);
  const int ncam = static_cast<int>(cameras.size());
  for (int c = 0; c < ncam; ++c) {
    const Eigen::Matrix4f view = cameras[c].view_matrix();
    const Eigen::Matrix4f proj = cameras[c].projection_matrix();
    glUniformMatrix4fv(loc_view, 1, GL_FALSE, view.data());
    glUniformMatrix4fv(loc_proj, 1, GL_FALSE, proj.data());
    for (std::size_t e = 0; e < envs.size(); ++e) {
      const int t = static_cast<int>(e) * ncam + c;
      glViewport((t % cols) * w, (t / cols) * h, w, h);
      for (const Instance& inst : envs[e]) {
        const GpuMesh& m = *meshes_[inst.mesh];
        const GpuMesh::Buffer& buffer = lit ? m.full : m.for_sensor();
        Eigen::Matrix4f model = inst.pose.matrix();
        model.block<3, 3>(0, 0) *= inst.scale;
        glUniformMatrix4fv(loc_model, 1, GL_FALSE, model.data());
        glUniform1f(loc_segment, inst.segment / 255.f);
        if (m.parts > 0) {
          part_matrices.resize(16 * inst.part_poses.size());
          for (std::size_t p = 0; p < inst.part_poses.size(); ++p) {
            Eigen::Map<Eigen::Matrix4f> dst(&part_matrices[16 * p]);
            dst = inst.part_poses[p].matrix();
          }
          glUniformMatrix4fv(loc_parts, m.parts, GL_FALSE, part_matrices.data());
          parts_set = true;
        } else if (parts_set) {
          glUniformMatrix4fv(loc_parts, 1, GL_FALSE, identity.data());
          parts_set = false;
        }
        glBindTexture(GL_TEXTURE_2D, m.texture ? m.texture : white_texture_);
        glBindVertexArray(buffer.vao);
        glDrawArrays(GL_TRIANGLES, 0, buffer.vertices);
      }
    }
  }
  glBindVertexArray(0);
  glFinish();
  check_gl("draw");
}

void Renderer::read_back(Target* target, int width, int height, std::vector<std::uint8_t>* rgba,
                         std::vector<float>* depth) {
  glBindFramebuffer(GL_READ_FRAMEBUFFER, target->fbo);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  const std::size_t n = static_cast<std::size_t>(width) * height;
  rgba->resize(n * 4);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, rgba->data());
  if (depth) {
    depth->resize(n);
    glReadBuffer(GL_COLOR_ATTACHMENT1);
    GLint format = 0, type = 0;
    glGetIntegerv(GL_IMPLEMENTATION_COLOR_READ_FORMAT, &format);
    glGetIntegerv(GL_IMPLEMENTATION_COLOR_READ_TYPE, &type);
    if (format == GL_RED && type == GL_FLOAT) {
      glReadPixels(0, 0, width, height, GL_RED, GL_FLOAT, depth->data());
    } else {  // RGBA/FLOAT is always readable from a float colour buffer
      scratch_.resize(n * 4);
      glReadPixels(0, 0, width, height, GL_RGBA, GL_FLOAT, scratch_.data());
      for (std::size_t i = 0; i < n; ++i) (*depth)[i] = scratch_[i * 4];
    }
  }
  check_gl("read-back");
}

const RgbdBatch& Renderer::render(const std::vector<Camera>& cameras,
                                  const std::vector<SceneInstances>& envs) {
  if (cameras.empty()) throw std::invalid_argument("Renderer::render: no cameras");
  const int w = cameras[0].intrinsics.width, h = cameras[0].intrinsics.height;
  for (const Camera& c : cameras)
    if (c.intrinsics.width != w || c.intrinsics.height != h)
      throw std::invalid_argument("Renderer::render: all cameras of a batch need one resolution");
  for (const auto& env : envs) check_instances("Renderer::render", env);
  context_->make_current();
  RgbdBatch& b = batch_;
  b.width = w;
  b.height = h;
  b.num_envs = static_cast<int>(envs.size());
  b.num_cameras = static_cast<int>(cameras.size());
  const int tiles = std::max(1, b.num_envs * b.num_cameras);
  // Near-square grid of tiles, within the framebuffer limits.
  int cols = 1;
  while (cols * cols < tiles) ++cols;
  cols = std::min(cols, std::max(1, max_fb_size_ / w));
  const int rows = (tiles + cols - 1) / cols;
  if (rows * h > max_fb_size_ || cols * w > max_fb_size_)
    throw std::runtime_error("render: " + std::to_string(tiles) + " tiles of " + std::to_string(w) +
                             "x" + std::to_string(h) + " exceed the GL framebuffer limit " +
                             std::to_string(max_fb_size_));
  b.cols = cols;
  b.rows = rows;
  b.fb_width = cols * w;
  b.fb_height = rows * h;
  Stopwatch sw;
  sensor_target_->resize(b.fb_width, b.fb_height);
  draw_tiles(sensor_target_.get(), cameras, envs, cols, false, Eigen::Vector3f::Zero(), {});
  timings_.draw_s = sw.lap();
  read_back(sensor_target_.get(), b.fb_width, b.fb_height, &b.rgba, &b.depth);
  timings_.readback_s = sw.lap();
  return b;
}

cv::Mat Renderer::render_frame(const Camera& camera, const SceneInstances& scene,
                               const FrameStyle& style) {
  check_instances("Renderer::render_frame", scene);
  context_->make_current();
  const int w = camera.intrinsics.width, h = camera.intrinsics.height;
  frame_target_->resize(w, h);
  draw_tiles(frame_target_.get(), {camera}, {scene}, 1, true, style.background, style);
  std::vector<std::uint8_t> rgba;
  read_back(frame_target_.get(), w, h, &rgba, nullptr);
  cv::Mat bgr(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::uint8_t* p = &rgba[(static_cast<std::size_t>(y) * w + x) * 4];
      bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(p[2], p[1], p[0]);
    }
  }
  return bgr;
}

}  // namespace reorient::render
