// t-SNE of the embeddings of single-axis rotation samples (paper appendix "Qualitative Angle
// t-SNE"): for each resampling, each axis X, Y, Z and each angle 0, step, ..., max, the
// embedding of the object's cloud rotated by that angle about that axis; then Barnes-Hut t-SNE
// (tsne.h). Plotted coloured by angle, marker by axis.
//
// JSON: {"diagnostic": "rotation_tsne", "object", "embedder", "settings", "tsne": options,
//        "points": [{"x", "y", "axis": "X", "deg", "resampling"}], "kl": [{"iteration", "kl"}],
//        "learning_rate", "seconds"}
#pragma once

#include <string>
#include <vector>

#include "engine/assets/objects.h"
#include "engine/diagnostics/embedder.h"
#include "engine/diagnostics/tsne.h"

namespace reorient::diagnostics {

struct RotationSamplesSettings {
  double max_degrees = 180;
  double step_degrees = 10;
  int resamplings = 6;
  std::uint64_t seed = 19;

  template <class V>
  void visit(V& v) {
    v("max_degrees", max_degrees, "largest single-axis rotation", Rule().gt(0).le(360));
    v("step_degrees", step_degrees, "angle step (from 0)", Rule().gt(0));
    v("resamplings", resamplings, "independent surface samples, each embedded at every rotation",
      Rule().ge(1));
    v("seed", seed, "seed of the surface samples");
  }
};

struct RotationTsneResult {
  std::string object;
  std::vector<int> axis;           ///< per point
  std::vector<double> deg;         ///< per point
  std::vector<int> resampling;     ///< per point
  Eigen::MatrixXd embeddings;      ///< (n, D) the encoder's
  TsneResult tsne;
  json to_json(const json& embedder, const RotationSamplesSettings& samples,
               const TsneOptions& options) const;
};

RotationTsneResult rotation_tsne(Embedder& embedder, const ObjectModel& object,
                                 const RotationSamplesSettings& samples, const TsneOptions& options,
                                 int batch_size = 64, const TsneCallback& on_report = nullptr);

}  // namespace reorient::diagnostics
