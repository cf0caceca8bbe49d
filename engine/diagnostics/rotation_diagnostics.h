// The rotation diagnostics of the paper (Section 3.2, appendix "Rotation Surface Plots",
// "Rotation axis Diagnostics", "Symmetry Stress Cases") on any Embedder, and their JSON form.
//
// Common conventions. Angles in the JSON are degrees (calibration: radians, as the metric).
// Axes are "X", "Y", "Z" of the object frame; R_a(θ) rotates by θ about axis a (so3.h: active,
// Hamilton). A "resampling" is an independent surface sample of the object (sample_surface,
// `num_points` points, stream seed.split(r)); within one resampling every rotated cloud is that
// same sample rotated, so differences come from the rotation alone. Reported values are the mean
// and sample std over the resamplings.
//
// JSON artifacts (every object carries "diagnostic", "object", "embedder" (Embedder::describe),
// "settings", and its data; arrays are plain numbers, null where undefined):
//  * sweep        {"diagnostic": "rotation_sweep", "angles_deg": [0, 10, ...],
//                  "surfaces": [{"axes": ["X","Y"], "x_axis": "X", "y_axis": "Y",
//                    "composition": "R = R_X(x) * R_Y(y)",
//                    "mean": [[...]], "std": [[...]]  // [row = y index][col = x index]
//                  }, YZ, ZX], "resamplings": 4, "value": "|z(R) - z(I)|"}
//  * axis_cosine  {"diagnostic": "axis_delta_cosine", "angles_deg": [step, ...],
//                  "cross_axis": [{"axes": ["X","Y"], "mean": [...], "std": [...]}, YZ, ZX]
//                     // cos(d_a(θ), d_b(θ)) at each angle, d_a(θ) = z(R_a(θ)) - z(I)
//                  "same_axis": [{"axis": "X", "angles_deg": [θ2, ...], "from_deg": [θ1, ...],
//                     "mean": [...], "std": [...]}, Y, Z]  // cos(d_a(θ_{k-1}), d_a(θ_k))
//                  "displacement_norm": [{"axis": "X", "mean": [...], "std": [...]}, Y, Z]}
//  * symmetry     {"diagnostic": "symmetry_stress", "angles_deg": [...], "threshold": 0.97,
//                  "pairs": [{"axis1": "X", "deg1": 110, "axis2": "Z", "deg2": 135,
//                     "cosine": 0.995, "geodesic_deg": ..., "distance1": |d1|, "distance2": |d2|}],
//                     // cross-axis pairs with cosine >= threshold, best first, at most top_k;
//                     // cosines of the displacements of the resampling-mean embeddings
//                  "pairs_above_threshold": count, "best": {same fields} (even below threshold)}
//  * calibration  {"diagnostic": "calibration", "angle_rad": [...], "distance": [...],
//                  "fit": {"slope", "intercept", "r2"}, "pearson", "spearman",
//                  "binned": {"centre": [...], "mean": [...], "std": [...], "count": [...]}}
#pragma once

#include <string>
#include <vector>

#include "engine/assets/objects.h"
#include "engine/core/config.h"
#include "engine/core/stats.h"
#include "engine/diagnostics/embedder.h"

namespace reorient::diagnostics {

struct SweepSettings {
  double max_degrees = 180;
  double step_degrees = 10;
  int resamplings = 4;
  std::uint64_t seed = 7;

  template <class V>
  void visit(V& v) {
    v("max_degrees", max_degrees, "largest rotation about each axis (grid from 0)",
      Rule().gt(0).le(360));
    v("step_degrees", step_degrees, "grid step", Rule().gt(0));
    v("resamplings", resamplings, "independent surface samples averaged", Rule().ge(1));
    v("seed", seed, "seed of the surface samples");
  }
};

struct SweepSurface {
  int axis_x = 0, axis_y = 1;
  std::vector<std::vector<double>> mean, std;  ///< [y index][x index]
};

struct SweepResult {
  std::string object;
  std::vector<double> angles_deg;
  std::vector<SweepSurface> surfaces;  ///< X-Y, Y-Z, Z-X
  int resamplings = 0;
  json to_json(const json& embedder, const SweepSettings& settings) const;
};

/// For each axis pair (X,Y), (Y,Z), (Z,X): |z(R_x(α) R_y(β)) - z(I)| on the grid α, β.
SweepResult rotation_sweep(Embedder& embedder, const ObjectModel& object,
                           const SweepSettings& settings, int batch_size = 64);

struct AxisCosineSettings {
  double max_degrees = 180;
  double step_degrees = 10;
  int resamplings = 4;
  std::uint64_t seed = 11;

  template <class V>
  void visit(V& v) {
    v("max_degrees", max_degrees, "largest single-axis rotation", Rule().gt(0).le(360));
    v("step_degrees", step_degrees, "angle step (the first angle is one step)", Rule().gt(0));
    v("resamplings", resamplings, "independent surface samples averaged", Rule().ge(1));
    v("seed", seed, "seed of the surface samples");
  }
};

struct MeanStd {
  std::vector<double> mean, std;
};

struct AxisCosineResult {
  std::string object;
  std::vector<double> angles_deg;     ///< step, 2 step, ... max
  MeanStd cross[3];                   ///< X-Y, Y-Z, Z-X at each angle
  MeanStd same[3];                    ///< axis X, Y, Z: angle k-1 vs k, for k = 1..
  MeanStd norm[3];                    ///< |d_a(θ)|
  int resamplings = 0;
  json to_json(const json& embedder, const AxisCosineSettings& settings) const;
};

AxisCosineResult axis_delta_cosine(Embedder& embedder, const ObjectModel& object,
                                   const AxisCosineSettings& settings, int batch_size = 64);

struct SymmetrySettings {
  double max_degrees = 180;
  double step_degrees = 5;
  int resamplings = 4;
  double threshold = 0.97;
  int top_k = 10;
  std::uint64_t seed = 13;

  template <class V>
  void visit(V& v) {
    v("max_degrees", max_degrees, "largest single-axis rotation searched", Rule().gt(0).le(360));
    v("step_degrees", step_degrees, "angle step of the search", Rule().gt(0));
    v("resamplings", resamplings, "independent surface samples averaged", Rule().ge(1));
    v("threshold", threshold, "displacement cosine that counts as a confusable pair",
      Rule().ge(-1).le(1));
    v("top_k", top_k, "pairs listed", Rule().ge(1));
    v("seed", seed, "seed of the surface samples");
  }
};

struct SymmetryPair {
  int axis1 = 0, axis2 = 1;
  double deg1 = 0, deg2 = 0;
  double cosine = 0;
  double geodesic_deg = 0;  ///< angle between the two rotations
  double distance1 = 0, distance2 = 0;  ///< |d1|, |d2|
  json to_json() const;
};

struct SymmetryResult {
  std::string object;
  std::vector<double> angles_deg;
  std::vector<SymmetryPair> pairs;  ///< >= threshold, best first, at most top_k
  int above_threshold = 0;
  SymmetryPair best;
  json to_json(const json& embedder, const SymmetrySettings& settings) const;
};

SymmetryResult symmetry_stress(Embedder& embedder, const ObjectModel& object,
                               const SymmetrySettings& settings, int batch_size = 64);

struct CalibrationSettings {
  int pairs = 256;
  int bins = 12;
  std::uint64_t seed = 17;

  template <class V>
  void visit(V& v) {
    v("pairs", pairs, "random pairs per object (angle ~ U[0, pi], q1 uniform)", Rule().ge(3));
    v("bins", bins, "angle bins of the calibration curve", Rule().ge(1));
    v("seed", seed, "seed of the pairs and surface samples");
  }
};

struct CalibrationResult {
  std::string object;
  std::vector<double> angle, distance;
  stats::LinearFit fit;
  double pearson = 0, spearman = 0;
  stats::Binned binned;
  json to_json(const json& embedder, const CalibrationSettings& settings) const;
};

/// Pairs: q1 uniform on SO(3), θ ~ U[0, π], q2 = q1 · (θ about a random axis); each side an
/// independent surface sample (as in training). Latent distance vs geodesic angle.
CalibrationResult calibration(Embedder& embedder, const ObjectModel& object,
                              const CalibrationSettings& settings, int batch_size = 64);

/// Cosine of two vectors; NaN when either is (numerically) zero.
double cosine(const Eigen::VectorXd& a, const Eigen::VectorXd& b);

/// A JSON number, or null for NaN / infinity.
json number_or_null(double v);

}  // namespace reorient::diagnostics
