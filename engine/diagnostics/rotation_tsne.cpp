#include "engine/diagnostics/rotation_tsne.h"

#include "engine/core/error.h"
#include "engine/core/rng.h"
#include "engine/geometry/mesh.h"

namespace reorient::diagnostics {

RotationTsneResult rotation_tsne(Embedder& embedder, const ObjectModel& object,
                                 const RotationSamplesSettings& s, const TsneOptions& options,
                                 int batch_size, const TsneCallback& on_report) {
  RotationTsneResult out;
  out.object = object.name;
  const std::vector<double> angles =
      angle_grid(0, s.max_degrees, s.step_degrees, "config.samples");
  const Eigen::Index per = 3 * static_cast<Eigen::Index>(angles.size());
  out.embeddings.resize(per * s.resamplings, embedder.dim());
  for (int r = 0; r < s.resamplings; ++r) {
    Rng rng = Rng(s.seed).split(static_cast<std::uint64_t>(r));
    const PointCloud base =
        sample_surface(object.mesh, static_cast<std::size_t>(embedder.num_points()), rng);
    std::vector<so3::Quat> rots;
    for (int a = 0; a < 3; ++a)
      for (double t : angles) {
        rots.push_back(axis_rotation(a, t));
        out.axis.push_back(a);
        out.deg.push_back(t);
        out.resampling.push_back(r);
      }
    out.embeddings.middleRows(r * per, per) = embed_rotations(embedder, base, rots, batch_size);
  }
  try {
    out.tsne = tsne(out.embeddings, options, on_report);
  } catch (const std::invalid_argument& e) {
    throw ConfigError("config.tsne", std::string(e.what()) + " (" +
                                         std::to_string(out.embeddings.rows()) +
                                         " rotation samples: raise resamplings or lower perplexity)");
  }
  return out;
}

json RotationTsneResult::to_json(const json& embedder, const RotationSamplesSettings& samples,
                                 const TsneOptions& options) const {
  json j = {{"diagnostic", "rotation_tsne"}, {"object", object}, {"embedder", embedder},
            {"settings", config::to_json(samples)}, {"tsne", config::to_json(options)}};
  j["points"] = json::array();
  for (Eigen::Index i = 0; i < tsne.embedding.rows(); ++i)
    j["points"].push_back({{"x", tsne.embedding(i, 0)}, {"y", tsne.embedding(i, 1)},
                           {"axis", axis_name(axis[i])}, {"deg", deg[i]},
                           {"resampling", resampling[i]}});
  j["kl"] = json::array();
  for (const auto& k : tsne.kl) j["kl"].push_back({{"iteration", k.iteration}, {"kl", k.kl}});
  j["learning_rate"] = tsne.learning_rate;
  j["iterations_done"] = tsne.iterations_done;
  j["seconds"] = tsne.affinity_seconds + tsne.optimise_seconds;
  return j;
}

}  // namespace reorient::diagnostics
