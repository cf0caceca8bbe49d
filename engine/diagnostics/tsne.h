// Barnes-Hut t-SNE (van der Maaten 2014, "Accelerating t-SNE using tree-based algorithms"),
// written from the published algorithm, to 2-D.
//
//  1. Input affinities. For each point i, its k = floor(3 * perplexity) nearest neighbours by
//     exact squared Euclidean distance (brute force, blocked; the kernel uses SQUARED distances);
//     the conditional p(j|i) ∝ exp(-beta_i d_ij^2) with beta_i found by bisection (doubling or
//     halving until bracketed, so it never gets stuck) until the entropy equals log(perplexity)
//     (natural log, tolerance 1e-5, at most 200 steps). Then P = (C + C^T) normalised to sum 1.
//     Requires n - 1 >= 3 * perplexity.
//  2. Gradient of KL(P || Q) with the Student-t kernel w_ij = 1 / (1 + |y_i - y_j|^2):
//       dC/dy_i = 4 [ Σ_j p_ij w_ij (y_i - y_j)  -  Σ_j w_ij^2 (y_i - y_j) / Z ],  Z = Σ_{k≠l} w_kl.
//     The attractive term runs over the sparse P; the repulsive term and Z use a quadtree over Y
//     (a cell of side s at distance d from y_i is summarised by its centre of mass when
//     s / d < theta) or, when theta == 0, the exact O(n^2) sum.
//  3. Optimisation: gradient descent with momentum (0.5 until `momentum_switch`, then 0.8),
//     per-coordinate gains (delta-bar-delta: +0.2 when the gradient's sign differs from the
//     previous update's, ×0.8 otherwise, floor 0.01), P multiplied by `early_exaggeration` for
//     the first `exaggeration_iterations`, learning rate 200 or "auto" = max(n / exaggeration /
//     4, 50), Y re-centred after every step. Init: N(0, 1e-4^2) from the seed, or PCA (the first
//     two principal components scaled so the first has std 1e-4, signs fixed).
//  4. KL(P || Q) of the real (unexaggerated) P every `report_every` iterations and at the end,
//     computed from the same Z as the gradient (exact when theta == 0, the tree's estimate
//     otherwise).
// Single-threaded: the result is a deterministic function of the input and the options.
//
// Example:
//   diagnostics::TsneOptions opt;            // perplexity 30, theta 0.5, 1000 iterations
//   opt.init = TsneInit::kPca;
//   auto r = diagnostics::tsne(X, opt);      // X (n, d); r.embedding (n, 2); r.kl per 50 its
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "engine/core/config.h"

namespace reorient::diagnostics {

/// Initial layout of t-SNE: N(0, 1e-4^2) from the seed, or the scaled first two principal
/// components.
enum class TsneInit { kRandom, kPca };
REORIENT_ENUM_NAMES(TsneInit, {TsneInit::kRandom, "random"}, {TsneInit::kPca, "pca"})

struct TsneOptions {
  double perplexity = 30;
  double theta = 0.5;
  int iterations = 1000;
  double early_exaggeration = 12;
  int exaggeration_iterations = 250;
  double initial_momentum = 0.5;
  double final_momentum = 0.8;
  int momentum_switch = 250;
  std::optional<double> learning_rate = 200.0;  ///< nullopt = "auto"
  TsneInit init = TsneInit::kRandom;
  std::uint64_t seed = 1;
  int report_every = 50;

  template <class V>
  void visit(V& v) {
    v("perplexity", perplexity, "effective number of neighbours (k = 3·perplexity kNN)",
      Rule().gt(1));
    v("theta", theta, "Barnes-Hut accuracy (0 = exact O(n^2) gradient)", Rule().ge(0).le(1));
    v("iterations", iterations, "gradient-descent iterations", Rule().ge(1));
    v("early_exaggeration", early_exaggeration, "P multiplier in the first iterations",
      Rule().ge(1));
    v("exaggeration_iterations", exaggeration_iterations,
      "iterations with exaggerated P (stop lying after)", Rule().ge(0));
    v("initial_momentum", initial_momentum, "momentum before momentum_switch",
      Rule().ge(0).lt(1));
    v("final_momentum", final_momentum, "momentum from momentum_switch on", Rule().ge(0).lt(1));
    v("momentum_switch", momentum_switch, "iteration where the momentum switches", Rule().ge(0));
    v("learning_rate", learning_rate, "step size; null = auto (max(n / exaggeration / 4, 50))",
      Rule().gt(0));
    v("init", init, "initial layout");
    v("seed", seed, "seed of the random initialisation");
    v("report_every", report_every, "KL divergence reported every N iterations", Rule().ge(1));
  }
};

/// Sparse symmetric joint probabilities P (n × n, sums to 1, zero diagonal).
using Affinities = Eigen::SparseMatrix<double, Eigen::RowMajor>;

/// Step 1 of the file comment. X is (n, d), one point per row. Throws std::invalid_argument when
/// n - 1 < 3 * perplexity or X has non-finite values.
Affinities input_affinities(const Eigen::MatrixXd& X, double perplexity);

/// Exact KL(P || Q(Y)) (O(n^2)).
double kl_divergence(const Affinities& P, const Eigen::MatrixXd& Y);

/// The gradient (n, 2) of KL(exaggeration·P || Q(Y)) w.r.t. Y: exact when theta == 0,
/// Barnes-Hut otherwise. `z_out` (optional) receives the (estimated) normaliser Z.
Eigen::MatrixXd kl_gradient(const Affinities& P, const Eigen::MatrixXd& Y, double theta,
                            double exaggeration = 1.0, double* z_out = nullptr);

struct TsneReport {
  int iteration = 0;  ///< iterations done (1-based count)
  double kl = 0;
};

struct TsneResult {
  Eigen::MatrixXd embedding;       ///< (n, 2)
  std::vector<TsneReport> kl;      ///< every report_every iterations and the last
  double learning_rate = 0;        ///< the one used (resolved "auto")
  int iterations_done = 0;         ///< < options.iterations when the callback stopped it
  double affinity_seconds = 0, optimise_seconds = 0;
};

/// Called at every report; return false to stop early (the result holds the layout so far).
using TsneCallback = std::function<bool(const TsneReport&)>;

/// Runs t-SNE. Throws std::invalid_argument for invalid options (naming the option).
TsneResult tsne(const Eigen::MatrixXd& X, const TsneOptions& options,
                const TsneCallback& on_report = nullptr);

/// Fraction of each point's k nearest neighbours in Y (Euclidean, excluding itself) that have
/// the same label; averaged over the points. Used to score how well t-SNE kept clusters.
double knn_label_agreement(const Eigen::MatrixXd& Y, const std::vector<int>& labels, int k);

}  // namespace reorient::diagnostics
