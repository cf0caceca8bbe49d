#include "engine/diagnostics/rotation_diagnostics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "engine/core/numbers.h"
#include "engine/core/rng.h"
#include "engine/geometry/mesh.h"

namespace reorient::diagnostics {
namespace {

constexpr int kPairs[3][2] = {{0, 1}, {1, 2}, {2, 0}};
const double kNaN = std::numeric_limits<double>::quiet_NaN();

PointCloud resampling(const ObjectModel& object, int n, std::uint64_t seed, int r) {
  Rng rng = Rng(seed).split(static_cast<std::uint64_t>(r));
  return sample_surface(object.mesh, static_cast<std::size_t>(n), rng);
}

// Mean and sample std of the finite values (NaN when there are none).
std::pair<double, double> mean_std(const std::vector<double>& v) {
  std::vector<double> f;
  for (double x : v)
    if (std::isfinite(x)) f.push_back(x);
  if (f.empty()) return {kNaN, kNaN};
  return {stats::mean(f), stats::stddev(f)};
}

MeanStd reduce(const std::vector<std::vector<double>>& per_index) {
  MeanStd out;
  for (const auto& v : per_index) {
    const auto [m, s] = mean_std(v);
    out.mean.push_back(m);
    out.std.push_back(s);
  }
  return out;
}

json array_of(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(number_or_null(x));
  return a;
}

json matrix_of(const std::vector<std::vector<double>>& m) {
  json a = json::array();
  for (const auto& row : m) a.push_back(array_of(row));
  return a;
}

json mean_std_json(const MeanStd& m) { return {{"mean", array_of(m.mean)}, {"std", array_of(m.std)}}; }

json header(const char* diagnostic, const std::string& object, const json& embedder,
            const json& settings) {
  return {{"diagnostic", diagnostic}, {"object", object}, {"embedder", embedder},
          {"settings", settings}};
}

// Single-axis rotation embeddings of one resampling: ref (1, D) and per axis (K, D).
struct AxisEmbeddings {
  Eigen::VectorXd ref;
  Eigen::MatrixXd axis[3];
};

AxisEmbeddings embed_axes(Embedder& e, const PointCloud& base, const std::vector<double>& angles,
                          int batch) {
  std::vector<so3::Quat> rots = {so3::Quat::Identity()};
  for (int a = 0; a < 3; ++a)
    for (double t : angles) rots.push_back(axis_rotation(a, t));
  const Eigen::MatrixXd z = embed_rotations(e, base, rots, batch);
  AxisEmbeddings out;
  out.ref = z.row(0).transpose();
  const Eigen::Index k = static_cast<Eigen::Index>(angles.size());
  for (int a = 0; a < 3; ++a) out.axis[a] = z.middleRows(1 + a * k, k);
  return out;
}

}  // namespace

double cosine(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const double na = a.norm(), nb = b.norm();
  const double scale = std::max({1.0, std::abs(a.maxCoeff()), std::abs(b.maxCoeff())});
  if (na <= 1e-12 * scale || nb <= 1e-12 * scale) return kNaN;
  return std::clamp(a.dot(b) / (na * nb), -1.0, 1.0);
}

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

SweepResult rotation_sweep(Embedder& embedder, const ObjectModel& object,
                           const SweepSettings& s, int batch) {
  SweepResult out;
  out.object = object.name;
  out.angles_deg = angle_grid(0, s.max_degrees, s.step_degrees, "config.sweep");
  out.resamplings = s.resamplings;
  const std::size_t g = out.angles_deg.size();
  // values[pair][row][col][resampling]
  std::vector<std::vector<std::vector<std::vector<double>>>> values(
      3, std::vector<std::vector<std::vector<double>>>(g, std::vector<std::vector<double>>(g)));
  for (int r = 0; r < s.resamplings; ++r) {
    const PointCloud base = resampling(object, embedder.num_points(), s.seed, r);
    std::vector<so3::Quat> rots = {so3::Quat::Identity()};
    for (const auto& p : kPairs)
      for (std::size_t row = 0; row < g; ++row)
        for (std::size_t col = 0; col < g; ++col)
          rots.push_back(axis_rotation(p[0], out.angles_deg[col]) *
                         axis_rotation(p[1], out.angles_deg[row]));
    const Eigen::MatrixXd z = embed_rotations(embedder, base, rots, batch);
    std::size_t at = 1;
    for (int p = 0; p < 3; ++p)
      for (std::size_t row = 0; row < g; ++row)
        for (std::size_t col = 0; col < g; ++col)
          values[p][row][col].push_back((z.row(at++) - z.row(0)).norm());
  }
  for (int p = 0; p < 3; ++p) {
    SweepSurface surf;
    surf.axis_x = kPairs[p][0];
    surf.axis_y = kPairs[p][1];
    for (std::size_t row = 0; row < g; ++row) {
      const MeanStd m = reduce(values[p][row]);
      surf.mean.push_back(m.mean);
      surf.std.push_back(m.std);
    }
    out.surfaces.push_back(std::move(surf));
  }
  return out;
}

json SweepResult::to_json(const json& embedder, const SweepSettings& settings) const {
  json j = header("rotation_sweep", object, embedder, config::to_json(settings));
  j["value"] = "|z(R) - z(I)|";
  j["resamplings"] = resamplings;
  j["angles_deg"] = angles_deg;
  j["surfaces"] = json::array();
  for (const auto& s : surfaces) {
    const std::string x = axis_name(s.axis_x), y = axis_name(s.axis_y);
    j["surfaces"].push_back({{"axes", {x, y}}, {"x_axis", x}, {"y_axis", y},
                             {"composition", "R = R_" + x + "(x) * R_" + y + "(y)"},
                             {"layout", "mean[row = y angle index][col = x angle index]"},
                             {"mean", matrix_of(s.mean)}, {"std", matrix_of(s.std)}});
  }
  return j;
}

AxisCosineResult axis_delta_cosine(Embedder& embedder, const ObjectModel& object,
                                   const AxisCosineSettings& s, int batch) {
  AxisCosineResult out;
  out.object = object.name;
  out.angles_deg = angle_grid(s.step_degrees, s.max_degrees, s.step_degrees, "config.axis_cosine");
  out.resamplings = s.resamplings;
  const std::size_t k = out.angles_deg.size();
  using PerIndex = std::vector<std::vector<double>>;
  PerIndex cross[3], same[3], norm[3];
  for (int i = 0; i < 3; ++i) {
    cross[i].assign(k, {});
    same[i].assign(k > 0 ? k - 1 : 0, {});
    norm[i].assign(k, {});
  }
  for (int r = 0; r < s.resamplings; ++r) {
    const PointCloud base = resampling(object, embedder.num_points(), s.seed, r);
    const AxisEmbeddings z = embed_axes(embedder, base, out.angles_deg, batch);
    Eigen::MatrixXd d[3];
    for (int a = 0; a < 3; ++a) d[a] = z.axis[a].rowwise() - z.ref.transpose();
    for (std::size_t t = 0; t < k; ++t) {
      for (int p = 0; p < 3; ++p)
        cross[p][t].push_back(
            cosine(d[kPairs[p][0]].row(t).transpose(), d[kPairs[p][1]].row(t).transpose()));
      for (int a = 0; a < 3; ++a) {
        norm[a][t].push_back(d[a].row(t).norm());
        if (t > 0)
          same[a][t - 1].push_back(cosine(d[a].row(t - 1).transpose(), d[a].row(t).transpose()));
      }
    }
  }
  for (int i = 0; i < 3; ++i) {
    out.cross[i] = reduce(cross[i]);
    out.same[i] = reduce(same[i]);
    out.norm[i] = reduce(norm[i]);
  }
  return out;
}

json AxisCosineResult::to_json(const json& embedder, const AxisCosineSettings& settings) const {
  json j = header("axis_delta_cosine", object, embedder, config::to_json(settings));
  j["resamplings"] = resamplings;
  j["angles_deg"] = angles_deg;
  j["displacement"] = "d_a(theta) = z(R_a(theta)) - z(I)";
  j["cross_axis"] = json::array();
  j["same_axis"] = json::array();
  j["displacement_norm"] = json::array();
  const std::vector<double> to(angles_deg.begin() + std::min<std::size_t>(1, angles_deg.size()),
                               angles_deg.end());
  const std::vector<double> from(angles_deg.begin(),
                                 angles_deg.end() - std::min<std::size_t>(1, angles_deg.size()));
  for (int p = 0; p < 3; ++p) {
    json c = mean_std_json(cross[p]);
    c["axes"] = {axis_name(kPairs[p][0]), axis_name(kPairs[p][1])};
    j["cross_axis"].push_back(c);
    json sa = mean_std_json(same[p]);
    sa["axis"] = axis_name(p);
    sa["from_deg"] = from;
    sa["angles_deg"] = to;
    j["same_axis"].push_back(sa);
    json n = mean_std_json(norm[p]);
    n["axis"] = axis_name(p);
    j["displacement_norm"].push_back(n);
  }
  return j;
}

json SymmetryPair::to_json() const {
  return {{"axis1", axis_name(axis1)}, {"deg1", deg1}, {"axis2", axis_name(axis2)},
          {"deg2", deg2}, {"cosine", number_or_null(cosine)}, {"geodesic_deg", geodesic_deg},
          {"distance1", distance1}, {"distance2", distance2}};
}

SymmetryResult symmetry_stress(Embedder& embedder, const ObjectModel& object,
                               const SymmetrySettings& s, int batch) {
  SymmetryResult out;
  out.object = object.name;
  out.angles_deg = angle_grid(s.step_degrees, s.max_degrees, s.step_degrees, "config.symmetry");
  const Eigen::Index k = static_cast<Eigen::Index>(out.angles_deg.size());
  Eigen::MatrixXd d[3];
  for (int a = 0; a < 3; ++a) d[a] = Eigen::MatrixXd::Zero(k, embedder.dim());
  for (int r = 0; r < s.resamplings; ++r) {
    const PointCloud base = resampling(object, embedder.num_points(), s.seed, r);
    const AxisEmbeddings z = embed_axes(embedder, base, out.angles_deg, batch);
    for (int a = 0; a < 3; ++a) d[a] += (z.axis[a].rowwise() - z.ref.transpose()) / s.resamplings;
  }
  std::vector<SymmetryPair> all;
  for (const auto& p : kPairs) {
    for (Eigen::Index i = 0; i < k; ++i) {
      for (Eigen::Index j = 0; j < k; ++j) {
        SymmetryPair sp;
        sp.axis1 = p[0];
        sp.axis2 = p[1];
        sp.deg1 = out.angles_deg[i];
        sp.deg2 = out.angles_deg[j];
        sp.cosine = cosine(d[p[0]].row(i).transpose(), d[p[1]].row(j).transpose());
        if (!std::isfinite(sp.cosine)) continue;
        sp.geodesic_deg = so3::geodesic(axis_rotation(p[0], sp.deg1), axis_rotation(p[1], sp.deg2)) *
                          180.0 / kPi;
        sp.distance1 = d[p[0]].row(i).norm();
        sp.distance2 = d[p[1]].row(j).norm();
        all.push_back(sp);
      }
    }
  }
  // Best first; ties in a fixed order (axes, then angles) so the list is deterministic.
  std::stable_sort(all.begin(), all.end(),
                   [](const SymmetryPair& a, const SymmetryPair& b) { return a.cosine > b.cosine; });
  if (!all.empty()) out.best = all.front();
  else out.best.cosine = kNaN;  // every displacement was zero
  for (const auto& sp : all) {
    if (sp.cosine < s.threshold) break;
    ++out.above_threshold;
    if (static_cast<int>(out.pairs.size()) < s.top_k) out.pairs.push_back(sp);
  }
  return out;
}

json SymmetryResult::to_json(const json& embedder, const SymmetrySettings& settings) const {
  json j = header("symmetry_stress", object, embedder, config::to_json(settings));
  j["angles_deg"] = angles_deg;
  j["threshold"] = settings.threshold;
  j["cosine_of"] = "displacements of the resampling-mean embeddings, d = z(R_a(deg)) - z(I)";
  j["pairs"] = json::array();
  for (const auto& p : pairs) j["pairs"].push_back(p.to_json());
  j["pairs_above_threshold"] = above_threshold;
  j["best"] = best.to_json();
  return j;
}

CalibrationResult calibration(Embedder& embedder, const ObjectModel& object,
                              const CalibrationSettings& s, int batch) {
  CalibrationResult out;
  out.object = object.name;
  Rng rng(s.seed);
  std::vector<PointCloud> clouds;
  std::vector<so3::Quat> rots;
  const std::size_t n = static_cast<std::size_t>(embedder.num_points());
  for (int i = 0; i < s.pairs; ++i) {
    const so3::Quat q1 = so3::random_uniform(rng);
    const double theta = rng.uniform(0, kPi);
    const so3::Quat q2 = (q1 * so3::random_at_angle(theta, rng)).normalized();
    for (const so3::Quat& q : {q1, q2}) {
      clouds.push_back(sample_surface(object.mesh, n, rng));
      rotate(&clouds.back(), q);
      rots.push_back(q);
    }
    out.angle.push_back(so3::geodesic(q1, q2));
  }
  const Eigen::MatrixXd z = embed_clouds(embedder, clouds, rots, batch);
  for (int i = 0; i < s.pairs; ++i) out.distance.push_back((z.row(2 * i) - z.row(2 * i + 1)).norm());
  out.fit = stats::linear_fit(out.angle, out.distance);
  out.pearson = stats::pearson(out.angle, out.distance);
  out.spearman = stats::spearman(out.angle, out.distance);
  out.binned = stats::bin_by(out.angle, out.distance, 0, kPi, s.bins);
  return out;
}

json CalibrationResult::to_json(const json& embedder, const CalibrationSettings& settings) const {
  json j = header("calibration", object, embedder, config::to_json(settings));
  j["x"] = "geodesic angle (rad)";
  j["y"] = "latent distance |z1 - z2|";
  j["angle_rad"] = array_of(angle);
  j["distance"] = array_of(distance);
  j["fit"] = {{"slope", number_or_null(fit.slope)}, {"intercept", number_or_null(fit.intercept)},
              {"r2", number_or_null(fit.r2)}};
  j["pearson"] = number_or_null(pearson);
  j["spearman"] = number_or_null(spearman);
  json counts = json::array();
  for (auto c : binned.count) counts.push_back(c);
  j["binned"] = {{"centre", array_of(binned.centre)}, {"mean", array_of(binned.mean)},
                 {"std", array_of(binned.stddev)}, {"count", counts}};
  return j;
}

}  // namespace reorient::diagnostics
