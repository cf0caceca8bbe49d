#include "engine/geometry/ply.h"

#include "engine/core/fs.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string_view>
#include <vector>

namespace reorient {
namespace {

// ------------------------------------------------------------------------------------------
// Header model.

enum class Type { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };
enum class Encoding { kAscii, kLittle, kBig };

struct Property {
  std::string name;
  Type type = Type::kFloat32;  // the item type for a list
  bool is_list = false;
  Type count_type = Type::kUint8;
};

struct Element {
  std::string name;
  std::size_t count = 0;
  std::vector<Property> properties;
};

struct Header {
  Encoding encoding = Encoding::kAscii;
  std::vector<Element> elements;
  std::size_t data_offset = 0;  // first byte after the end_header line
};

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& what) {
  throw PlyError("PLY file '" + path.string() + "': " + what);
}

bool parse_type(const std::string& s, Type* t) {
  static const std::pair<const char*, Type> kNames[] = {
      {"char", Type::kInt8},       {"int8", Type::kInt8},       {"uchar", Type::kUint8},
      {"uint8", Type::kUint8},     {"short", Type::kInt16},     {"int16", Type::kInt16},
      {"ushort", Type::kUint16},   {"uint16", Type::kUint16},   {"int", Type::kInt32},
      {"int32", Type::kInt32},     {"uint", Type::kUint32},     {"uint32", Type::kUint32},
      {"float", Type::kFloat32},   {"float32", Type::kFloat32}, {"double", Type::kFloat64},
      {"float64", Type::kFloat64}};
  for (const auto& [name, type] : kNames) {
    if (s == name) {
      *t = type;
      return true;
    }
  }
  return false;
}

std::size_t type_size(Type t) {
  switch (t) {
    case Type::kInt8:
    case Type::kUint8: return 1;
    case Type::kInt16:
    case Type::kUint16: return 2;
    case Type::kInt32:
    case Type::kUint32:
    case Type::kFloat32: return 4;
    case Type::kFloat64: return 8;
  }
  return 0;
}

bool is_float(Type t) { return t == Type::kFloat32 || t == Type::kFloat64; }

Header parse_header(const std::string& bytes, const std::filesystem::path& path) {
  Header h;
  std::size_t pos = 0;
  bool saw_format = false;
  for (int line_no = 1;; ++line_no) {
    if (pos >= bytes.size()) fail(path, "header ends before 'end_header' (truncated header)");
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) eol = bytes.size();
    std::string line = bytes.substr(pos, eol - pos);
    pos = std::min(eol + 1, bytes.size());
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream in(line);
    std::vector<std::string> tok;
    for (std::string t; in >> t;) tok.push_back(t);
    if (line_no == 1 && (tok.size() != 1 || tok[0] != "ply")) {
      fail(path, "bad magic: the first line is not 'ply'");
    }
    if (eol == bytes.size() && line != "end_header") {
      fail(path, "header ends before 'end_header' (truncated header)");
    }
    if (line_no == 1) continue;
    const std::string where = "header line " + std::to_string(line_no) + " '" + line + "'";
    if (tok.empty()) continue;
    const std::string& key = tok[0];
    if (key == "comment" || key == "obj_info") continue;
    if (key == "end_header") break;
    if (key == "format") {
      if (tok.size() != 3) fail(path, "malformed " + where);
      if (tok[1] == "ascii") {
        h.encoding = Encoding::kAscii;
      } else if (tok[1] == "binary_little_endian") {
        h.encoding = Encoding::kLittle;
      } else if (tok[1] == "binary_big_endian") {
        h.encoding = Encoding::kBig;
      } else {
        fail(path, "unsupported format '" + tok[1] + "'");
      }
      if (tok[2] != "1.0") fail(path, "unsupported format version '" + tok[2] + "'");
      saw_format = true;
    } else if (key == "element") {
      if (tok.size() != 3) fail(path, "malformed " + where);
      Element e;
      e.name = tok[1];
      char* end = nullptr;
      errno = 0;
      const unsigned long long n = std::strtoull(tok[2].c_str(), &end, 10);
      if (*end != '\0' || tok[2][0] == '-' || errno == ERANGE) {
        fail(path, "bad element count in " + where);
      }
      e.count = static_cast<std::size_t>(n);
      h.elements.push_back(std::move(e));
    } else if (key == "property") {
      if (h.elements.empty()) fail(path, "property before any element in " + where);
      Property p;
      if (tok.size() == 5 && tok[1] == "list") {
        p.is_list = true;
        if (!parse_type(tok[2], &p.count_type) || is_float(p.count_type) ||
            !parse_type(tok[3], &p.type)) {
          fail(path, "unknown or invalid list type in " + where);
        }
        p.name = tok[4];
      } else if (tok.size() == 3) {
        if (!parse_type(tok[1], &p.type)) fail(path, "unknown property type in " + where);
        p.name = tok[2];
      } else {
        fail(path, "malformed " + where);
      }
      h.elements.back().properties.push_back(std::move(p));
    } else {
      fail(path, "unexpected " + where);
    }
  }
  if (!saw_format) fail(path, "the header has no 'format' line");
  h.data_offset = pos;
  return h;
}

// ------------------------------------------------------------------------------------------
// Data readers: one value at a time, as a double.

class BinaryReader {
 public:
  BinaryReader(const std::string& bytes, std::size_t offset, bool big_endian,
               const std::filesystem::path& path)
      : p_(bytes.data() + offset), end_(bytes.data() + bytes.size()), big_(big_endian),
        path_(path) {}

  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }

  void skip(std::size_t n, const std::string& what) {
    if (n > remaining()) truncated(what);
    p_ += n;
  }

  double value(Type t, const std::string& what) {
    const std::size_t n = type_size(t);
    if (n > remaining()) truncated(what);
    unsigned char b[8];
    std::memcpy(b, p_, n);
    p_ += n;
    if (big_) std::reverse(b, b + n);
    // b now holds the value little-endian; assemble it independently of the host order.
    std::uint64_t u = 0;
    for (std::size_t i = 0; i < n; ++i) u |= static_cast<std::uint64_t>(b[i]) << (8 * i);
    switch (t) {
      case Type::kInt8: return static_cast<std::int8_t>(u);
      case Type::kUint8: return static_cast<std::uint8_t>(u);
      case Type::kInt16: return static_cast<std::int16_t>(u);
      case Type::kUint16: return static_cast<std::uint16_t>(u);
      case Type::kInt32: return static_cast<std::int32_t>(u);
      case Type::kUint32: return static_cast<std::uint32_t>(u);
      case Type::kFloat32: {
        const auto bits = static_cast<std::uint32_t>(u);
        float f;
        std::memcpy(&f, &bits, 4);
        return f;
      }
      case Type::kFloat64: {
        double d;
        std::memcpy(&d, &u, 8);
        return d;
      }
    }
    return 0.0;
  }

 private:
  [[noreturn]] void truncated(const std::string& what) {
    fail(path_, "truncated data: the file ends inside " + what);
  }

  const char* p_;
  const char* end_;
  bool big_;
  const std::filesystem::path& path_;
};

class AsciiReader {
 public:
  AsciiReader(const std::string& bytes, std::size_t offset, const std::filesystem::path& path)
      : p_(bytes.c_str() + offset), end_(bytes.c_str() + bytes.size()), path_(path) {}

  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }

  double value(const std::string& what) {
    while (p_ < end_ && std::isspace(static_cast<unsigned char>(*p_))) ++p_;
    if (p_ >= end_) fail(path_, "truncated data: the file ends inside " + what);
    char* stop = nullptr;
    const double v = std::strtod(p_, &stop);
    if (stop == p_ || (stop < end_ && !std::isspace(static_cast<unsigned char>(*stop)))) {
      const char* tok_end = p_;
      while (tok_end < end_ && !std::isspace(static_cast<unsigned char>(*tok_end))) ++tok_end;
      fail(path_, "bad number '" + std::string(p_, tok_end) + "' in " + what);
    }
    p_ = stop;
    return v;
  }

 private:
  const char* p_;
  const char* end_;
  const std::filesystem::path& path_;
};

std::size_t list_count(double v, const std::filesystem::path& path, const std::string& what) {
  if (!(v >= 0.0) || v != std::floor(v) || v > 1e12) {
    fail(path, "bad list length " + std::to_string(v) + " in " + what);
  }
  return static_cast<std::size_t>(v);
}

// The smallest number of bytes (binary) or characters (ascii) one item of `e` occupies.
std::size_t min_item_size(const Element& e, bool ascii) {
  std::size_t n = 0;
  for (const Property& p : e.properties) {
    n += ascii ? 2 : type_size(p.is_list ? p.count_type : p.type);
  }
  return n;
}

std::string read_whole_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) fail(path, "read error");
  return ss.str();
}

// ------------------------------------------------------------------------------------------
// Writing.

void put_u32(std::string* out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

void put_f32(std::string* out, float f) {
  std::uint32_t bits;
  std::memcpy(&bits, &f, 4);
  put_u32(out, bits);
}

std::uint8_t to_u8(float c) {
  if (!(c > 0.f)) return 0;  // also NaN
  if (c >= 1.f) return 255;
  return static_cast<std::uint8_t>(std::lround(c * 255.f));
}

void write_atomic(const std::filesystem::path& path, const std::string& bytes) {
  try {
    write_file_atomic(path, bytes);
  } catch (const std::runtime_error& e) {
    fail(path, e.what());
  }
}

void append_vertex(std::string* out, PlyFormat format, const Eigen::Vector3f& p,
                   const Eigen::Vector3f& c) {
  if (format == PlyFormat::kBinary) {
    for (int i = 0; i < 3; ++i) put_f32(out, p[i]);
    for (int i = 0; i < 3; ++i) out->push_back(static_cast<char>(to_u8(c[i])));
  } else {
    char line[128];
    const int n = std::snprintf(line, sizeof line, "%.9g %.9g %.9g %d %d %d\n", p.x(), p.y(),
                                p.z(), to_u8(c.x()), to_u8(c.y()), to_u8(c.z()));
    out->append(line, static_cast<std::size_t>(n));
  }
}

std::string vertex_header(PlyFormat format, std::size_t n) {
  return std::string("ply\nformat ") +
         (format == PlyFormat::kBinary ? "binary_little_endian" : "ascii") +
         " 1.0\ncomment written by reorient\nelement vertex " + std::to_string(n) +
         "\nproperty float x\nproperty float y\nproperty float z\n"
         "property uchar red\nproperty uchar green\nproperty uchar blue\n";
}

}  // namespace

void write_ply(const std::filesystem::path& path, const PointCloud& cloud, PlyFormat format) {
  std::string out = vertex_header(format, cloud.size()) + "end_header\n";
  out.reserve(out.size() + cloud.size() * (format == PlyFormat::kBinary ? 15 : 64));
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    append_vertex(&out, format, cloud.xyz(i), cloud.rgb(i));
  }
  write_atomic(path, out);
}

void write_mesh_ply(const std::filesystem::path& path, const Mesh& mesh) {
  mesh.check();
  const std::vector<Eigen::Vector3f> colors = per_vertex_colors(mesh);
  std::string out = vertex_header(PlyFormat::kBinary, mesh.vertices.size()) + "element face " +
                    std::to_string(mesh.faces.size()) +
                    "\nproperty list uchar int vertex_indices\nend_header\n";
  out.reserve(out.size() + mesh.vertices.size() * 15 + mesh.faces.size() * 13);
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    append_vertex(&out, PlyFormat::kBinary, mesh.vertices[v], colors[v]);
  }
  for (const Eigen::Vector3i& f : mesh.faces) {
    out.push_back(3);
    for (int c = 0; c < 3; ++c) put_u32(&out, static_cast<std::uint32_t>(f[c]));
  }
  write_atomic(path, out);
}

PointCloud read_ply(const std::filesystem::path& path) {
  const std::string bytes = read_whole_file(path);
  const Header h = parse_header(bytes, path);
  const bool ascii = h.encoding == Encoding::kAscii;
  BinaryReader bin(bytes, h.data_offset, h.encoding == Encoding::kBig, path);
  AsciiReader txt(bytes, h.data_offset, path);
  auto read_value = [&](Type t, const std::string& what) {
    return ascii ? txt.value(what) : bin.value(t, what);
  };

  const Element* vertex = nullptr;
  for (const Element& e : h.elements) {
    if (e.name == "vertex") vertex = &e;
  }
  if (vertex == nullptr) fail(path, "no 'vertex' element in the header");
  // Slots: x y z red green blue; -1 where absent.
  static const char* kAliases[6][3] = {{"x", "x", "x"},
                                       {"y", "y", "y"},
                                       {"z", "z", "z"},
                                       {"red", "r", "diffuse_red"},
                                       {"green", "g", "diffuse_green"},
                                       {"blue", "b", "diffuse_blue"}};
  std::vector<int> slot(vertex->properties.size(), -1);
  std::vector<bool> found(6, false);
  double color_scale[3] = {1.0, 1.0, 1.0};
  for (std::size_t i = 0; i < vertex->properties.size(); ++i) {
    const Property& p = vertex->properties[i];
    for (int s = 0; s < 6; ++s) {
      if (found[s] || p.is_list) continue;
      if (p.name == kAliases[s][0] || p.name == kAliases[s][1] || p.name == kAliases[s][2]) {
        slot[i] = s;
        found[s] = true;
        if (s >= 3 && !is_float(p.type)) {
          const bool wide = p.type == Type::kUint16 || p.type == Type::kInt16;
          color_scale[s - 3] = wide ? 1.0 / 65535.0 : 1.0 / 255.0;
        }
        break;
      }
    }
  }
  for (int s = 0; s < 3; ++s) {
    if (!found[s]) fail(path, std::string("the vertex element has no '") + kAliases[s][0] + "'");
  }
  const bool has_color = found[3] && found[4] && found[5];

  PointCloud cloud;
  for (const Element& e : h.elements) {
    const bool is_vertex = &e == vertex;
    // Refuse counts the remaining data cannot hold before allocating for them.
    const std::size_t min_size = min_item_size(e, ascii);
    const std::size_t left = ascii ? txt.remaining() + 1 : bin.remaining();
    if (min_size > 0 && e.count > left / min_size) {
      fail(path, "truncated data: element '" + e.name + "' declares " + std::to_string(e.count) +
                     " items but only " + std::to_string(left) + " bytes remain");
    }
    const bool has_list = std::any_of(e.properties.begin(), e.properties.end(),
                                      [](const Property& p) { return p.is_list; });
    if (!is_vertex && !ascii && !has_list) {
      bin.skip(e.count * min_size, "element '" + e.name + "'");
      continue;
    }
    if (is_vertex) cloud = PointCloud(e.count);
    for (std::size_t i = 0; i < e.count; ++i) {
      const std::string what = "element '" + e.name + "' item " + std::to_string(i);
      for (std::size_t k = 0; k < e.properties.size(); ++k) {
        const Property& p = e.properties[k];
        if (p.is_list) {
          const std::size_t n = list_count(read_value(p.count_type, what), path, what);
          if (ascii) {
            for (std::size_t j = 0; j < n; ++j) txt.value(what);
          } else {
            if (n > bin.remaining() / type_size(p.type)) {
              fail(path, "truncated data: the file ends inside the list of " + what);
            }
            bin.skip(n * type_size(p.type), what);
          }
          continue;
        }
        const double v = read_value(p.type, what);
        if (!is_vertex || slot[k] < 0) continue;
        float* pt = cloud.point(i);
        if (slot[k] < 3) {
          pt[slot[k]] = static_cast<float>(v);
        } else {
          const double c = v * color_scale[slot[k] - 3];
          pt[slot[k]] = c > 0.0 ? static_cast<float>(std::min(c, 1.0)) : 0.f;  // NaN -> 0
        }
      }
      if (is_vertex && !has_color) {
        float* pt = cloud.point(i);
        pt[3] = pt[4] = pt[5] = 0.6f;
      }
    }
  }
  return cloud;
}

}  // namespace reorient
