// Wavefront OBJ + MTL loading (the subset YCB and common exporters write).
//
// Geometry: v (x y z [w] or x y z r g b), vt, f with v, v/vt, v//vn, v/vt/vn and negative
// indices, polygons fan-triangulated; vn, o, g, s, l, p are skipped. Materials: newmtl, Kd,
// map_Kd (the texture replaces Kd, as exporters such as Blender mean it). One texture per mesh:
// the first textured material that faces use wins; faces of other textured materials get their
// Kd (with a warning). Missing libraries, materials or textures are warnings and those faces
// take the fallback colour.
#include <Eigen/Core>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "engine/assets/objects.h"
#include "engine/core/strings.h"

namespace reorient {
namespace {

namespace fs = std::filesystem;

std::string read_file(const fs::path& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MeshLoadError(std::string("cannot open ") + what + " '" + path.string() + "'");
  std::ostringstream buf;
  buf << in.rdbuf();
  return buf.str();
}

[[noreturn]] void fail(const fs::path& path, std::size_t line, const std::string& what) {
  throw MeshLoadError("'" + path.string() + "', line " + std::to_string(line) + ": " + what);
}

// The tokens of one line, '#' starting a comment.
class Line {
 public:
  Line(const char* begin, const char* end) : p_(begin), end_(end) {
    if (const void* hash = std::memchr(begin, '#', end - begin))
      end_ = static_cast<const char*>(hash);
  }
  bool done() {
    skip();
    return p_ == end_;
  }
  std::string_view token() {
    skip();
    const char* start = p_;
    while (p_ < end_ && !space(*p_)) ++p_;
    return {start, static_cast<std::size_t>(p_ - start)};
  }
  /// The rest of the line without surrounding blanks (names may contain spaces).
  std::string rest() {
    skip();
    const char* e = end_;
    while (e > p_ && space(e[-1])) --e;
    return std::string(p_, e);
  }
  /// Next token as a finite float; false if there is no token or it is not a number.
  bool number(float* out) {
    const std::string_view t = token();
    if (t.empty()) return false;
    const char* s = t.data() + (t[0] == '+' ? 1 : 0);
    const auto r = std::from_chars(s, t.data() + t.size(), *out);
    return r.ec == std::errc() && r.ptr == t.data() + t.size() && std::isfinite(*out);
  }

 private:
  static bool space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
  void skip() {
    while (p_ < end_ && space(*p_)) ++p_;
  }
  const char* p_;
  const char* end_;
};

// Calls f(line_number, Line) for every line of `text`.
template <class F>
void for_each_line(const std::string& text, F&& f) {
  const char* p = text.data();
  const char* const end = p + text.size();
  for (std::size_t number = 1; p < end; ++number) {
    const char* nl = static_cast<const char*>(std::memchr(p, '\n', end - p));
    const char* e = nl ? nl : end;
    f(number, Line(p, e));
    p = nl ? nl + 1 : end;
  }
}

struct Material {
  std::optional<Eigen::Vector3f> kd;
  fs::path texture;  // empty: none
};

std::map<std::string, Material> parse_mtl(const fs::path& path, const std::string& text) {
  std::map<std::string, Material> out;
  Material* current = nullptr;
  for_each_line(text, [&](std::size_t n, Line line) {
    const std::string_view key = line.token();
    if (key == "newmtl") {
      const std::string name = line.rest();
      if (name.empty()) fail(path, n, "newmtl without a name");
      current = &out[name];
    } else if (key == "Kd" || key == "map_Kd") {
      if (!current) fail(path, n, std::string(key) + " before any newmtl");
      if (key == "Kd") {
        Eigen::Vector3f c;
        for (int k = 0; k < 3; ++k) {
          if (!line.number(&c[k])) fail(path, n, "Kd needs three numbers");
        }
        current->kd = c;
      } else {
        // Options (-s 1 1 1, -clamp on, ...) come first: the file is the rest of the line if
        // that exists, otherwise its last token.
        const std::string rest = line.rest();
        if (rest.empty()) fail(path, n, "map_Kd without a file name");
        fs::path file = path.parent_path() / rest;
        if (!fs::exists(file))
          file = path.parent_path() / rest.substr(rest.find_last_of(" \t") + 1);
        current->texture = file;
      }
    }
  });
  return out;
}

std::shared_ptr<const Texture> load_texture(const fs::path& path) {
  const cv::Mat bgr = cv::imread(path.string(), cv::IMREAD_COLOR);
  if (bgr.empty()) return nullptr;
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  auto tex = std::make_shared<Texture>();
  tex->width = rgb.cols;
  tex->height = rgb.rows;
  tex->rgb.resize(static_cast<std::size_t>(rgb.cols) * rgb.rows * 3);
  for (int row = 0; row < rgb.rows; ++row)
    std::memcpy(tex->rgb.data() + static_cast<std::size_t>(row) * rgb.cols * 3, rgb.ptr(row),
                static_cast<std::size_t>(rgb.cols) * 3);
  return tex;
}

// The mass in a sibling model.urdf (<mass value="..."/>), 0 if there is none.
double urdf_mass(const fs::path& dir, std::vector<std::string>* warnings) {
  const fs::path urdf = dir / "model.urdf";
  if (!fs::exists(urdf)) return 0.0;
  std::string text;
  try {
    text = read_file(urdf, "URDF file");
  } catch (const MeshLoadError& e) {
    warnings->push_back(e.what());
    return 0.0;
  }
  static const std::regex kMass(R"re(<mass\s+value\s*=\s*"([^"]*)")re");
  std::smatch m;
  if (std::regex_search(text, m, kMass)) {
    char* end = nullptr;
    const std::string value = m[1].str();
    const double mass = std::strtod(value.c_str(), &end);
    if (end != value.c_str() && *end == '\0' && std::isfinite(mass) && mass > 0.0) return mass;
  }
  warnings->push_back("'" + urdf.string() + "': no usable <mass value=\"...\"/>; mass_kg = 0");
  return 0.0;
}

struct Corner {
  int v, vt;  // vt = -1: none
};

}  // namespace

ObjectModel load_obj(const fs::path& obj_path, std::vector<std::string>* warnings,
                     const Eigen::Vector3f& fallback_color) {
  std::vector<std::string> local_warnings;
  if (!warnings) warnings = &local_warnings;
  const std::string text = read_file(obj_path, "OBJ file");

  std::vector<Eigen::Vector3f> positions, colors;
  std::vector<Eigen::Vector2f> texcoords;
  std::vector<Eigen::Vector3i> faces, face_vt;
  std::vector<int> face_material;
  std::vector<std::string> material_names, libraries;
  std::map<std::string, int> material_index;
  int current_material = -1;
  std::size_t lines = 0;
  std::set<std::string> ignored;
  std::vector<Corner> corners;

  auto resolve = [&](long index, std::size_t count, std::size_t n, const char* what) {
    const long resolved = index > 0 ? index - 1 : static_cast<long>(count) + index;
    if (index == 0 || resolved < 0 || resolved >= static_cast<long>(count))
      fail(obj_path, n,
           std::string(what) + " index " + std::to_string(index) + " out of range (" +
               std::to_string(count) + " defined so far)");
    return static_cast<int>(resolved);
  };
  auto parse_int = [&](std::string_view s, std::size_t n, std::string_view token) {
    long v = 0;
    const char* b = s.data() + (!s.empty() && s[0] == '+' ? 1 : 0);
    const auto r = std::from_chars(b, s.data() + s.size(), v);
    if (s.empty() || r.ec != std::errc() || r.ptr != s.data() + s.size())
      fail(obj_path, n, "bad face vertex \"" + std::string(token) + "\"");
    return v;
  };

  for_each_line(text, [&](std::size_t n, Line line) {
    lines = n;
    const std::string_view key = line.token();
    if (key.empty()) return;
    if (key == "v") {
      float c[7];
      int count = 0;
      while (!line.done()) {
        if (count == 7 || !line.number(&c[count]))
          fail(obj_path, n, "bad vertex: expected 3, 4 or 6 numbers");
        ++count;
      }
      if (count != 3 && count != 4 && count != 6)
        fail(obj_path, n, "bad vertex: expected 3, 4 or 6 numbers, got " + std::to_string(count));
      positions.emplace_back(c[0], c[1], c[2]);
      if (count == 6) colors.emplace_back(c[3], c[4], c[5]);
    } else if (key == "vt") {
      float c[3] = {0.f, 0.f, 0.f};
      int count = 0;
      while (!line.done()) {
        if (count == 3 || !line.number(&c[count]))
          fail(obj_path, n, "bad texture coordinate: expected 1 to 3 numbers");
        ++count;
      }
      if (count == 0) fail(obj_path, n, "bad texture coordinate: no numbers");
      texcoords.emplace_back(c[0], c[1]);
    } else if (key == "f") {
      corners.clear();
      while (!line.done()) {
        const std::string_view t = line.token();
        const std::size_t s1 = t.find('/');
        Corner c{resolve(parse_int(t.substr(0, s1), n, t), positions.size(), n, "vertex"), -1};
        if (s1 != std::string_view::npos) {
          const std::string_view rest = t.substr(s1 + 1);
          const std::string_view vt = rest.substr(0, rest.find('/'));
          if (!vt.empty()) c.vt = resolve(parse_int(vt, n, t), texcoords.size(), n, "texture");
        }
        if (!corners.empty() && (c.vt < 0) != (corners[0].vt < 0))
          fail(obj_path, n, "face mixes corners with and without texture coordinates");
        corners.push_back(c);
      }
      if (corners.size() < 3)
        fail(obj_path, n,
             "a face needs at least 3 vertices, got " + std::to_string(corners.size()));
      for (std::size_t k = 1; k + 1 < corners.size(); ++k) {
        faces.emplace_back(corners[0].v, corners[k].v, corners[k + 1].v);
        face_vt.emplace_back(corners[0].vt, corners[k].vt, corners[k + 1].vt);
        face_material.push_back(current_material);
      }
    } else if (key == "usemtl") {
      const std::string name = line.rest();
      auto [it, added] = material_index.emplace(name, static_cast<int>(material_names.size()));
      if (added) material_names.push_back(name);
      current_material = it->second;
    } else if (key == "mtllib") {
      const std::string name = line.rest();
      if (name.empty()) fail(obj_path, n, "mtllib without a file name");
      libraries.push_back(name);
    } else if (key != "vn" && key != "o" && key != "g" && key != "s" && key != "l" && key != "p" &&
               key != "vp") {
      ignored.insert(std::string(key));
    }
  });
  if (faces.empty()) fail(obj_path, lines, "no faces in the file");
  if (!ignored.empty())
    warnings->push_back("'" + obj_path.string() + "': ignored statements: " + join(ignored));

  // Materials of every library that loads; later definitions of a name win.
  std::map<std::string, Material> materials;
  bool libraries_missing = false;
  for (const std::string& lib : libraries) {
    const fs::path mtl = obj_path.parent_path() / lib;
    if (!fs::exists(mtl)) {
      warnings->push_back("'" + obj_path.string() + "': material library '" + mtl.string() +
                          "' not found; its materials use the fallback colour");
      libraries_missing = true;
      continue;
    }
    for (auto& [name, m] : parse_mtl(mtl, read_file(mtl, "MTL file"))) materials[name] = m;
  }

  // Per material used: texture it (the first textured one that loads), or a flat colour.
  std::vector<bool> textured(material_names.size(), false);
  std::vector<Eigen::Vector3f> flat(material_names.size(), fallback_color);
  std::vector<bool> used(material_names.size(), false);
  for (int m : face_material) {
    if (m >= 0) used[m] = true;
  }
  std::shared_ptr<const Texture> texture;
  fs::path texture_path;
  for (std::size_t m = 0; m < material_names.size(); ++m) {
    if (!used[m]) continue;
    const std::string& name = material_names[m];
    auto it = materials.find(name);
    if (it == materials.end()) {
      if (!libraries_missing)  // a missing library was reported already
        warnings->push_back("'" + obj_path.string() + "': material '" + name + "' is not defined" +
                            (libraries.empty() ? " (no mtllib)" : "") +
                            "; using the fallback colour");
      continue;
    }
    const Material& mat = it->second;
    flat[m] = mat.kd ? *mat.kd : fallback_color;
    if (mat.texture.empty()) continue;
    if (texture && mat.texture != texture_path) {
      warnings->push_back("'" + obj_path.string() + "': several textures; keeping '" +
                          texture_path.string() + "', material '" + name +
                          "' is coloured by its Kd");
      continue;
    }
    if (!texture) {
      texture = load_texture(mat.texture);
      if (!texture) {
        warnings->push_back("'" + obj_path.string() + "': texture '" + mat.texture.string() +
                            "' of material '" + name +
                            "' cannot be read; using the fallback colour");
        flat[m] = fallback_color;
        continue;
      }
      texture_path = mat.texture;
    }
    textured[m] = true;
  }

  ObjectModel model;
  Mesh& mesh = model.mesh;
  mesh.vertices = std::move(positions);
  mesh.faces = std::move(faces);
  mesh.default_color = fallback_color;
  if (!colors.empty()) {
    if (colors.size() == mesh.vertices.size())
      mesh.vertex_colors = std::move(colors);
    else
      warnings->push_back("'" + obj_path.string() + "': only some vertices have colours; ignored");
  }
  bool any_flat = false, any_textured = false, missing_uv = false;
  std::vector<Eigen::Vector3f> face_colors(mesh.faces.size(), fallback_color);
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const int m = face_material[f];
    if (m < 0) continue;
    if (textured[m] && face_vt[f][0] >= 0) {
      any_textured = true;
      continue;
    }
    missing_uv |= textured[m];
    face_colors[f] = flat[m];
    any_flat |= flat[m] != fallback_color;
  }
  if (missing_uv)
    warnings->push_back("'" + obj_path.string() +
                        "': faces of a textured material without texture coordinates use Kd");
  if (any_flat) mesh.face_colors = std::move(face_colors);
  if (any_textured) {
    mesh.texture = texture;
    mesh.uvs = std::move(texcoords);
    mesh.face_uvs.resize(mesh.faces.size(), Eigen::Vector3i::Constant(-1));
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
      const int m = face_material[f];
      if (m >= 0 && textured[m] && face_vt[f][0] >= 0) mesh.face_uvs[f] = face_vt[f];
    }
  }
  try {
    mesh.check();
  } catch (const std::invalid_argument& e) {
    throw MeshLoadError("'" + obj_path.string() + "': " + e.what());
  }

  const fs::path dir = fs::absolute(obj_path).parent_path();
  model.name = dir.filename().string();
  if (model.name.empty()) model.name = obj_path.stem().string();
  model.mass_kg = urdf_mass(dir, warnings);
  model.extents = bounding_box(mesh).sizes();
  return model;
}

}  // namespace reorient
