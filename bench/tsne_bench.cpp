#include <string>

#include "bench/benchmarks.h"
#include "engine/core/rng.h"
#include "engine/diagnostics/tsne.h"

namespace reorient::bench {

// n points in `dims` dimensions: `clusters` Gaussian blobs (unit std) around centres drawn
// N(0, 3^2) per coordinate -- separated but not trivially so in 128-D.
int bench_tsne(const std::vector<std::string>& args) {
  int n = 5000, dims = 128, clusters = 10, iterations = 1000;
  double theta = 0.5, perplexity = 30;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const auto next = [&] { return i + 1 < args.size() ? args[++i] : std::string(); };
    if (args[i] == "--n") n = std::stoi(next());
    else if (args[i] == "--dims") dims = std::stoi(next());
    else if (args[i] == "--clusters") clusters = std::stoi(next());
    else if (args[i] == "--iterations") iterations = std::stoi(next());
    else if (args[i] == "--theta") theta = std::stod(next());
    else if (args[i] == "--perplexity") perplexity = std::stod(next());
    else {
      std::fprintf(stderr, "bench tsne: unknown argument %s\n", args[i].c_str());
      return 2;
    }
  }
  Rng rng(42);
  Eigen::MatrixXd centres(clusters, dims), X(n, dims);
  for (int c = 0; c < clusters; ++c)
    for (int d = 0; d < dims; ++d) centres(c, d) = 3.0 * rng.normal();
  std::vector<int> labels(n);
  for (int i = 0; i < n; ++i) {
    labels[i] = i % clusters;
    for (int d = 0; d < dims; ++d) X(i, d) = centres(labels[i], d) + rng.normal();
  }
  diagnostics::TsneOptions opt;
  opt.theta = theta;
  opt.perplexity = perplexity;
  opt.iterations = iterations;
  const auto r = diagnostics::tsne(X, opt);
  emit("tsne", json{{"n", n}, {"dims", dims}, {"clusters", clusters}, {"theta", theta},
                    {"perplexity", perplexity}, {"iterations", r.iterations_done},
                    {"affinity_s", r.affinity_seconds}, {"optimise_s", r.optimise_seconds},
                    {"total_s", r.affinity_seconds + r.optimise_seconds},
                    {"kl_first", r.kl.front().kl}, {"kl_final", r.kl.back().kl},
                    {"knn10_cluster_agreement", diagnostics::knn_label_agreement(r.embedding, labels, 10)}});
  return 0;
}

}  // namespace reorient::bench
