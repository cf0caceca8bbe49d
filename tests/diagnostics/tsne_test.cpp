#include "engine/diagnostics/tsne.h"

#include <gtest/gtest.h>

#include <cmath>

#include "engine/core/rng.h"

namespace reorient::diagnostics {
namespace {

Eigen::MatrixXd gaussian_clusters(int clusters, int per_cluster, int dims, double spread,
                                  std::vector<int>* labels, std::uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXd centres(clusters, dims);
  for (int c = 0; c < clusters; ++c)
    for (int d = 0; d < dims; ++d) centres(c, d) = spread * rng.normal();
  Eigen::MatrixXd X(clusters * per_cluster, dims);
  labels->clear();
  for (int c = 0; c < clusters; ++c)
    for (int i = 0; i < per_cluster; ++i) {
      for (int d = 0; d < dims; ++d) X(c * per_cluster + i, d) = centres(c, d) + rng.normal();
      labels->push_back(c);
    }
  return X;
}

TEST(Tsne, AffinitiesAreSymmetricNormalisedAndCalibrated) {
  std::vector<int> labels;
  const Eigen::MatrixXd X = gaussian_clusters(3, 40, 5, 5.0, &labels, 3);
  const Affinities P = input_affinities(X, 10);
  EXPECT_NEAR(P.sum(), 1.0, 1e-12);
  const Eigen::MatrixXd D = Eigen::MatrixXd(P);
  EXPECT_LT((D - D.transpose()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(D.diagonal().cwiseAbs().maxCoeff(), 0.0);
  // Each point has 3·perplexity = 30 neighbours of its own plus those that chose it.
  for (int i = 0; i < D.rows(); ++i) EXPECT_GE((D.row(i).array() > 0).count(), 30);
  EXPECT_THROW(input_affinities(X.topRows(30), 10), std::invalid_argument);
}

TEST(Tsne, ExactGradientMatchesFiniteDifferences) {
  std::vector<int> labels;
  const Eigen::MatrixXd X = gaussian_clusters(2, 6, 4, 3.0, &labels, 5);
  const Affinities P = input_affinities(X, 3);  // k = 9 <= n - 1 = 11
  Rng rng(7);
  Eigen::MatrixXd Y(X.rows(), 2);
  for (int i = 0; i < Y.rows(); ++i)
    for (int c = 0; c < 2; ++c) Y(i, c) = rng.normal();
  const Eigen::MatrixXd g = kl_gradient(P, Y, 0.0);
  const double h = 1e-6;
  double max_err = 0, max_g = 0;
  for (int i = 0; i < Y.rows(); ++i)
    for (int c = 0; c < 2; ++c) {
      Eigen::MatrixXd a = Y, b = Y;
      a(i, c) += h;
      b(i, c) -= h;
      const double fd = (kl_divergence(P, a) - kl_divergence(P, b)) / (2 * h);
      max_err = std::max(max_err, std::abs(fd - g(i, c)));
      max_g = std::max(max_g, std::abs(g(i, c)));
    }
  EXPECT_GT(max_g, 1e-3);
  EXPECT_LT(max_err, 1e-6 * std::max(1.0, max_g));
}

TEST(Tsne, BarnesHutGradientApproximatesTheExactOne) {
  std::vector<int> labels;
  const Eigen::MatrixXd X = gaussian_clusters(5, 60, 10, 4.0, &labels, 11);
  const Affinities P = input_affinities(X, 15);
  Rng rng(13);
  Eigen::MatrixXd Y(X.rows(), 2);
  for (int i = 0; i < Y.rows(); ++i)
    for (int c = 0; c < 2; ++c) Y(i, c) = 5 * rng.normal();
  double z_exact = 0, z_bh = 0, z_fine = 0;
  const Eigen::MatrixXd g0 = kl_gradient(P, Y, 0.0, 1.0, &z_exact);
  const Eigen::MatrixXd g5 = kl_gradient(P, Y, 0.5, 1.0, &z_bh);
  const Eigen::MatrixXd g1 = kl_gradient(P, Y, 0.1, 1.0, &z_fine);
  EXPECT_NEAR(z_bh / z_exact, 1.0, 0.02);
  EXPECT_NEAR(z_fine / z_exact, 1.0, 1e-3);
  const double e5 = (g5 - g0).norm() / g0.norm(), e1 = (g1 - g0).norm() / g0.norm();
  EXPECT_LT(e5, 0.05);
  EXPECT_LT(e1, e5);
  EXPECT_LT(e1, 0.01);
}

TEST(Tsne, SeparatesTenClustersIn50DAndKlDecreases) {
  std::vector<int> labels;
  const Eigen::MatrixXd X = gaussian_clusters(10, 200, 50, 3.0, &labels, 17);
  // Well separated: in 50-D every point's 10 nearest neighbours are in its own cluster.
  TsneOptions opt;  // perplexity 30, theta 0.5, 1000 iterations, lr 200, random init
  opt.seed = 2;
  const TsneResult r = tsne(X, opt);
  ASSERT_EQ(r.embedding.rows(), 2000);
  ASSERT_EQ(r.iterations_done, 1000);
  ASSERT_EQ(r.kl.size(), 20u);
  EXPECT_EQ(r.kl.front().iteration, 50);
  EXPECT_EQ(r.kl.back().iteration, 1000);
  const double agreement = knn_label_agreement(r.embedding, labels, 10);
  EXPECT_GE(agreement, 0.9);
  // After the exaggeration phase the KL goes down to well below where it started.
  const double at300 = r.kl[5].kl, final_kl = r.kl.back().kl;
  EXPECT_LT(final_kl, r.kl.front().kl);
  EXPECT_LT(final_kl, at300);
  for (std::size_t i = 6; i < r.kl.size(); ++i) EXPECT_LE(r.kl[i].kl, r.kl[i - 1].kl + 1e-3);
  EXPECT_GT(final_kl, 0.0);
  std::printf("10 clusters: 10-NN agreement %.4f, KL %.4f -> %.4f, %.2f s + %.2f s\n", agreement,
              r.kl.front().kl, final_kl, r.affinity_seconds, r.optimise_seconds);
}

TEST(Tsne, DeterministicForASeedAndPcaInitWorks) {
  std::vector<int> labels;
  const Eigen::MatrixXd X = gaussian_clusters(4, 40, 8, 4.0, &labels, 23);
  TsneOptions opt;
  opt.perplexity = 10;
  opt.iterations = 300;
  opt.learning_rate.reset();  // auto: max(160 / 12 / 4, 50) = 50
  const TsneResult a = tsne(X, opt), b = tsne(X, opt);
  EXPECT_DOUBLE_EQ(a.learning_rate, 50.0);
  EXPECT_EQ((a.embedding - b.embedding).cwiseAbs().maxCoeff(), 0.0);
  opt.seed = 99;
  const TsneResult c = tsne(X, opt);
  EXPECT_GT((a.embedding - c.embedding).cwiseAbs().maxCoeff(), 1e-6);
  opt.init = TsneInit::kPca;
  const TsneResult p1 = tsne(X, opt), p2 = tsne(X, opt);
  EXPECT_EQ((p1.embedding - p2.embedding).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GE(knn_label_agreement(p1.embedding, labels, 5), 0.9);
  // Early stop through the callback.
  int calls = 0;
  const TsneResult s = tsne(X, opt, [&](const TsneReport&) { return ++calls < 2; });
  EXPECT_EQ(s.iterations_done, 100);
  opt.init = static_cast<TsneInit>(7);  // not a declared value
  EXPECT_THROW(tsne(X, opt), std::invalid_argument);
}

}  // namespace
}  // namespace reorient::diagnostics
