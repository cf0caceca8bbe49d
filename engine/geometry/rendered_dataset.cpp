#include "engine/geometry/rendered_dataset.h"

#include <array>
#include <cstring>
#include <stdexcept>

#include "engine/core/error.h"
#include "engine/core/fs.h"

namespace reorient {
namespace {

constexpr char kMagic[8] = {'R', 'R', 'C', 'L', 'O', 'U', 'D', '1'};

template <class T>
void put(std::string* out, const T& v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof v);
}

class Reader {
 public:
  Reader(std::string bytes, std::string name) : b_(std::move(bytes)), name_(std::move(name)) {}
  void read(void* dst, std::size_t n) {
    if (pos_ + n > b_.size()) throw RunError(name_ + ": truncated rendered-cloud file");
    std::memcpy(dst, b_.data() + pos_, n);
    pos_ += n;
  }
  template <class T>
  T get() {
    T v;
    read(&v, sizeof v);
    return v;
  }
  bool done() const { return pos_ == b_.size(); }

 private:
  std::string b_, name_;
  std::size_t pos_ = 0;
};

}  // namespace

void write_rendered_dataset(const std::filesystem::path& path, const RenderedDataset& d) {
  std::string out(kMagic, 8);
  put(&out, static_cast<std::uint32_t>(d.samples.size()));
  put(&out, static_cast<std::uint32_t>(d.num_points));
  put(&out, static_cast<std::uint32_t>(d.objects.size()));
  for (const auto& name : d.objects) {
    put(&out, static_cast<std::uint32_t>(name.size()));
    out += name;
  }
  for (const auto& s : d.samples) {
    if (s.cloud.size() != d.num_points || s.mask.size() != d.num_points)
      throw std::invalid_argument("write_rendered_dataset: a sample does not have num_points rows");
    put(&out, static_cast<std::uint32_t>(s.object));
    put(&out, static_cast<std::uint32_t>(s.visible));
    for (double q : so3::to_wxyz(s.orientation)) put(&out, q);
    for (int k = 0; k < 3; ++k) put(&out, s.position[k]);
    out.append(reinterpret_cast<const char*>(s.cloud.data()), s.cloud.values().size() * 4);
    out.append(reinterpret_cast<const char*>(s.mask.data()), s.mask.size());
  }
  write_file_atomic(path, out);
}

RenderedDataset read_rendered_dataset(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path))
    throw RunError("rendered dataset " + path.string() + " not found");
  Reader r(read_file(path), path.string());
  char magic[8];
  r.read(magic, 8);
  if (std::memcmp(magic, kMagic, 8) != 0)
    throw RunError(path.string() + ": not a rendered-cloud file (bad magic)");
  RenderedDataset d;
  const auto n = r.get<std::uint32_t>();
  d.num_points = r.get<std::uint32_t>();
  const auto num_objects = r.get<std::uint32_t>();
  for (std::uint32_t i = 0; i < num_objects; ++i) {
    std::string name(r.get<std::uint32_t>(), '\0');
    r.read(name.data(), name.size());
    d.objects.push_back(name);
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    RenderedSample s;
    s.object = static_cast<int>(r.get<std::uint32_t>());
    s.visible = r.get<std::uint32_t>();
    std::array<double, 4> q;
    for (double& c : q) c = r.get<double>();
    s.orientation = so3::from_wxyz(q);
    for (int k = 0; k < 3; ++k) s.position[k] = r.get<float>();
    s.cloud = PointCloud(d.num_points);
    r.read(s.cloud.data(), d.num_points * PointCloud::kStride * 4);
    s.mask.resize(d.num_points);
    r.read(s.mask.data(), d.num_points);
    if (s.object < 0 || s.object >= static_cast<int>(num_objects) || s.visible > d.num_points)
      throw RunError(path.string() + ": sample " + std::to_string(i) + " is inconsistent");
    d.samples.push_back(std::move(s));
  }
  if (!r.done()) throw RunError(path.string() + ": trailing bytes after the last sample");
  return d;
}

}  // namespace reorient
