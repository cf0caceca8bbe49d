#include "engine/diagnostics/tsne.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include "engine/core/rng.h"
#include "engine/core/timer.h"

namespace reorient::diagnostics {
namespace {

// Squared distances to the k nearest neighbours of every point (self excluded), ascending, ties
// broken by index. Blocked brute force: D = |x_i|^2 + |x_j|^2 - 2 x_i.x_j on centred data.
void nearest_neighbours(const Eigen::MatrixXd& X, int k, std::vector<int>* idx,
                        std::vector<double>* dist) {
  const Eigen::Index n = X.rows();
  const Eigen::MatrixXd Xc = X.rowwise() - X.colwise().mean();
  const Eigen::VectorXd sq = Xc.rowwise().squaredNorm();
  idx->assign(static_cast<std::size_t>(n) * k, 0);
  dist->assign(static_cast<std::size_t>(n) * k, 0.0);
  constexpr Eigen::Index kBlock = 256;
  std::vector<std::pair<double, int>> row(static_cast<std::size_t>(n));
  for (Eigen::Index b = 0; b < n; b += kBlock) {
    const Eigen::Index rows = std::min(kBlock, n - b);
    const Eigen::MatrixXd G = Xc.middleRows(b, rows) * Xc.transpose();  // (rows, n)
    for (Eigen::Index r = 0; r < rows; ++r) {
      const Eigen::Index i = b + r;
      row.clear();
      for (Eigen::Index j = 0; j < n; ++j) {
        if (j == i) continue;
        row.emplace_back(std::max(0.0, sq(i) + sq(j) - 2.0 * G(r, j)), static_cast<int>(j));
      }
      std::partial_sort(row.begin(), row.begin() + k, row.end());
      for (int m = 0; m < k; ++m) {
        (*idx)[i * k + m] = row[m].second;
        (*dist)[i * k + m] = row[m].first;
      }
    }
  }
}

// p(j|i) over the k neighbours with the entropy log(perplexity); written into `p`.
void calibrate_row(const double* d, int k, double perplexity, double* p) {
  const double target = std::log(perplexity);
  const double dmin = d[0];
  double mean_shift = 0;
  for (int m = 0; m < k; ++m) mean_shift += d[m] - dmin;
  mean_shift /= k;
  double beta = mean_shift > 0 ? 1.0 / mean_shift : 1.0;
  double lo = 0, hi = std::numeric_limits<double>::infinity();
  for (int step = 0; step < 200; ++step) {
    double sum = 0, weighted = 0;
    for (int m = 0; m < k; ++m) {
      p[m] = std::exp(-beta * (d[m] - dmin));
      sum += p[m];
      weighted += p[m] * (d[m] - dmin);
    }
    const double entropy = std::log(sum) + beta * weighted / sum;
    if (std::abs(entropy - target) < 1e-5) break;
    if (entropy > target) {  // too flat: sharpen
      lo = beta;
      beta = std::isinf(hi) ? beta * 2 : 0.5 * (beta + hi);
    } else {
      hi = beta;
      beta = lo == 0 ? beta / 2 : 0.5 * (lo + beta);
    }
  }
  double sum = 0;
  for (int m = 0; m < k; ++m) sum += (p[m] = std::exp(-beta * (d[m] - dmin)));
  for (int m = 0; m < k; ++m) p[m] /= sum;
}

// A point-region quadtree over the rows of Y (n, 2): each node keeps the count and coordinate
// sums of its points; a leaf holds one location (coincident points share a leaf).
class QuadTree {
 public:
  explicit QuadTree(const Eigen::MatrixXd& Y) : Y_(Y) {
    const Eigen::RowVector2d lo = Y.colwise().minCoeff(), hi = Y.colwise().maxCoeff();
    Node root;
    root.cx = 0.5 * (lo(0) + hi(0));
    root.cy = 0.5 * (lo(1) + hi(1));
    root.half = 0.5 * std::max(hi(0) - lo(0), hi(1) - lo(1)) * (1 + 1e-9) + 1e-12;
    nodes_.reserve(static_cast<std::size_t>(Y.rows()) * 2 + 1);
    nodes_.push_back(root);
    for (Eigen::Index i = 0; i < Y.rows(); ++i) insert(static_cast<int>(i));
  }

  // Adds Σ_j w_ij^2 (y_i - y_j) to (fx, fy) and Σ_j w_ij to z, over j != i.
  void repulsion(int i, double theta, double* fx, double* fy, double* z) const {
    const double yx = Y_(i, 0), yy = Y_(i, 1), theta2 = theta * theta;
    int stack[512];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& nd = nodes_[stack[--top]];
      if (nd.count == 0) continue;
      const double dx = yx - nd.sx / nd.count, dy = yy - nd.sy / nd.count;
      const double d2 = dx * dx + dy * dy;
      const bool leaf = nd.child < 0;
      if (leaf && d2 == 0) {  // the leaf of point i: coincident points have w = 1, no force
        *z += nd.count - 1;
        continue;
      }
      const double side = 2 * nd.half;
      if (leaf || side * side < theta2 * d2) {
        const double w = 1.0 / (1.0 + d2), mult = nd.count * w;
        *z += mult;
        *fx += mult * w * dx;
        *fy += mult * w * dy;
        continue;
      }
      for (int c = 0; c < 4; ++c) stack[top++] = nd.child + c;
    }
  }

 private:
  struct Node {
    double cx = 0, cy = 0, half = 0;
    double sx = 0, sy = 0;
    int count = 0;
    int child = -1;  ///< index of the first of four children, -1 for a leaf
    int point = -1;  ///< a point at the leaf's location
  };

  int quadrant(const Node& nd, double x, double y) const {
    return (x >= nd.cx ? 1 : 0) + (y >= nd.cy ? 2 : 0);
  }

  void split(int n) {
    const int first = static_cast<int>(nodes_.size());
    for (int c = 0; c < 4; ++c) {
      Node ch;
      ch.half = 0.5 * nodes_[n].half;
      ch.cx = nodes_[n].cx + ((c & 1) ? ch.half : -ch.half);
      ch.cy = nodes_[n].cy + ((c & 2) ? ch.half : -ch.half);
      nodes_.push_back(ch);
    }
    Node& nd = nodes_[n];
    nd.child = first;
    // The points already here all sit at Y(nd.point): move them down as one.
    const int p = nd.point;
    Node& ch = nodes_[first + quadrant(nd, Y_(p, 0), Y_(p, 1))];
    ch.count = nd.count;
    ch.sx = nd.sx;
    ch.sy = nd.sy;
    ch.point = p;
    nd.point = -1;
  }

  void insert(int i) {
    const double x = Y_(i, 0), y = Y_(i, 1);
    int n = 0;
    for (int depth = 0;; ++depth) {
      if (nodes_[n].child < 0) {
        Node& nd = nodes_[n];
        if (nd.count == 0 || (Y_(nd.point, 0) == x && Y_(nd.point, 1) == y) || depth > 48) {
          if (nd.count == 0) nd.point = i;
          nd.count += 1;
          nd.sx += x;
          nd.sy += y;
          return;
        }
        split(n);
      }
      Node& nd = nodes_[n];
      nd.count += 1;
      nd.sx += x;
      nd.sy += y;
      n = nd.child + quadrant(nd, x, y);
    }
  }

  const Eigen::MatrixXd& Y_;
  std::vector<Node> nodes_;
};

// The gradient of KL(exaggeration·P || Q) into `grad`; returns Z, and Σ p_ij log w_ij of the
// real P in `p_log_w` (for the KL).
double gradient_impl(const Affinities& P, const Eigen::MatrixXd& Y, double theta,
                     double exaggeration, Eigen::MatrixXd* grad, double* p_log_w) {
  const Eigen::Index n = Y.rows();
  Eigen::MatrixXd attr = Eigen::MatrixXd::Zero(n, 2), rep = Eigen::MatrixXd::Zero(n, 2);
  double plw = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Affinities::InnerIterator it(P, i); it; ++it) {
      const Eigen::Index j = it.col();
      const double dx = Y(i, 0) - Y(j, 0), dy = Y(i, 1) - Y(j, 1);
      const double w = 1.0 / (1.0 + dx * dx + dy * dy);
      attr(i, 0) += it.value() * w * dx;
      attr(i, 1) += it.value() * w * dy;
      plw += it.value() * std::log(w);
    }
  }
  double z = 0;
  if (theta == 0) {
    for (Eigen::Index i = 0; i < n; ++i) {
      for (Eigen::Index j = 0; j < n; ++j) {
        if (j == i) continue;
        const double dx = Y(i, 0) - Y(j, 0), dy = Y(i, 1) - Y(j, 1);
        const double w = 1.0 / (1.0 + dx * dx + dy * dy);
        z += w;
        rep(i, 0) += w * w * dx;
        rep(i, 1) += w * w * dy;
      }
    }
  } else {
    const QuadTree tree(Y);
    for (Eigen::Index i = 0; i < n; ++i)
      tree.repulsion(static_cast<int>(i), theta, &rep(i, 0), &rep(i, 1), &z);
  }
  *grad = 4.0 * (exaggeration * attr - rep / z);
  if (p_log_w) *p_log_w = plw;
  return z;
}

double p_log_p(const Affinities& P) {
  double s = 0;
  for (Eigen::Index i = 0; i < P.outerSize(); ++i)
    for (Affinities::InnerIterator it(P, i); it; ++it)
      if (it.value() > 0) s += it.value() * std::log(it.value());
  return s;
}

Eigen::MatrixXd pca_init(const Eigen::MatrixXd& X) {
  if (X.cols() < 2) throw std::invalid_argument("tsne: init \"pca\" needs at least 2 input dims");
  const Eigen::MatrixXd Xc = X.rowwise() - X.colwise().mean();
  const Eigen::MatrixXd cov = Xc.transpose() * Xc / std::max<Eigen::Index>(1, X.rows() - 1);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(cov);
  Eigen::MatrixXd V(X.cols(), 2);
  V.col(0) = es.eigenvectors().col(X.cols() - 1);
  V.col(1) = es.eigenvectors().col(X.cols() - 2);
  for (int c = 0; c < 2; ++c) {
    Eigen::Index at = 0;
    V.col(c).cwiseAbs().maxCoeff(&at);
    if (V(at, c) < 0) V.col(c) *= -1;
  }
  Eigen::MatrixXd Y = Xc * V;
  const double sd = std::sqrt((Y.col(0).array() - Y.col(0).mean()).square().sum() /
                              std::max<Eigen::Index>(1, Y.rows() - 1));
  return sd > 0 ? Eigen::MatrixXd(Y * (1e-4 / sd)) : Eigen::MatrixXd(Y);
}

}  // namespace

Affinities input_affinities(const Eigen::MatrixXd& X, double perplexity) {
  const Eigen::Index n = X.rows();
  if (!(perplexity > 0)) throw std::invalid_argument("tsne: perplexity must be > 0");
  const int k = static_cast<int>(std::floor(3 * perplexity));
  if (n - 1 < k)
    throw std::invalid_argument("tsne: perplexity " + std::to_string(perplexity) + " needs at least " +
                                std::to_string(k + 1) + " points (k = 3·perplexity neighbours), got " +
                                std::to_string(n));
  if (!X.allFinite()) throw std::invalid_argument("tsne: input has non-finite values");
  std::vector<int> idx;
  std::vector<double> dist;
  nearest_neighbours(X, k, &idx, &dist);
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<std::size_t>(n) * k * 2);
  std::vector<double> p(k);
  for (Eigen::Index i = 0; i < n; ++i) {
    calibrate_row(dist.data() + i * k, k, perplexity, p.data());
    for (int m = 0; m < k; ++m) {
      const int j = idx[i * k + m];
      trip.emplace_back(static_cast<int>(i), j, p[m]);
      trip.emplace_back(j, static_cast<int>(i), p[m]);
    }
  }
  Affinities P(n, n);
  P.setFromTriplets(trip.begin(), trip.end());  // sums duplicates: C + C^T
  P /= P.sum();
  return P;
}

double kl_divergence(const Affinities& P, const Eigen::MatrixXd& Y) {
  Eigen::MatrixXd g;
  double plw = 0;
  const double z = gradient_impl(P, Y, 0.0, 1.0, &g, &plw);
  return p_log_p(P) - plw + P.sum() * std::log(z);
}

Eigen::MatrixXd kl_gradient(const Affinities& P, const Eigen::MatrixXd& Y, double theta,
                            double exaggeration, double* z_out) {
  Eigen::MatrixXd g;
  const double z = gradient_impl(P, Y, theta, exaggeration, &g, nullptr);
  if (z_out) *z_out = z;
  return g;
}

TsneResult tsne(const Eigen::MatrixXd& X, const TsneOptions& o, const TsneCallback& on_report) {
  auto bad = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("tsne: " + field + " " + why);
  };
  if (o.theta < 0 || o.theta > 1) bad("theta", "must be in [0, 1]");
  if (o.iterations < 1) bad("iterations", "must be >= 1");
  if (o.early_exaggeration < 1) bad("early_exaggeration", "must be >= 1");
  if (o.learning_rate && !(*o.learning_rate > 0)) bad("learning_rate", "must be > 0");
  if (o.init != TsneInit::kRandom && o.init != TsneInit::kPca)
    bad("init", "must be \"random\" or \"pca\"");
  if (o.report_every < 1) bad("report_every", "must be >= 1");

  TsneResult r;
  Stopwatch sw;
  const Affinities P = input_affinities(X, o.perplexity);
  r.affinity_seconds = sw.lap();
  const Eigen::Index n = X.rows();
  const double plp = p_log_p(P);
  r.learning_rate = o.learning_rate ? *o.learning_rate
                                    : std::max(n / o.early_exaggeration / 4.0, 50.0);
  Eigen::MatrixXd Y(n, 2);
  if (o.init == TsneInit::kPca) {
    Y = pca_init(X);
  } else {
    Rng rng(o.seed);
    for (Eigen::Index i = 0; i < n; ++i)
      for (int c = 0; c < 2; ++c) Y(i, c) = 1e-4 * rng.normal();
  }
  Eigen::MatrixXd update = Eigen::MatrixXd::Zero(n, 2), gains = Eigen::MatrixXd::Ones(n, 2), grad;
  for (int it = 0; it < o.iterations; ++it) {
    const double exaggeration = it < o.exaggeration_iterations ? o.early_exaggeration : 1.0;
    const double momentum = it < o.momentum_switch ? o.initial_momentum : o.final_momentum;
    double plw = 0;
    const bool report = (it + 1) % o.report_every == 0 || it + 1 == o.iterations;
    const double z = gradient_impl(P, Y, o.theta, exaggeration, &grad, &plw);
    for (Eigen::Index i = 0; i < n; ++i) {
      for (int c = 0; c < 2; ++c) {
        double& g = gains(i, c);
        g = ((grad(i, c) > 0) != (update(i, c) > 0)) ? g + 0.2 : g * 0.8;
        g = std::max(g, 0.01);
        update(i, c) = momentum * update(i, c) - r.learning_rate * g * grad(i, c);
      }
    }
    Y += update;
    Y.rowwise() -= Y.colwise().mean();
    r.iterations_done = it + 1;
    if (report) {
      // KL of the layout the gradient was taken at (the Z and w of that pass).
      TsneReport rep{it + 1, plp - plw + std::log(z)};
      r.kl.push_back(rep);
      if (on_report && !on_report(rep)) break;
    }
  }
  r.embedding = std::move(Y);
  r.optimise_seconds = sw.seconds();
  return r;
}

double knn_label_agreement(const Eigen::MatrixXd& Y, const std::vector<int>& labels, int k) {
  const Eigen::Index n = Y.rows();
  if (static_cast<Eigen::Index>(labels.size()) != n || k < 1 || k >= n)
    throw std::invalid_argument("knn_label_agreement: need one label per row and 1 <= k < n");
  std::vector<std::pair<double, int>> row;
  double total = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    row.clear();
    for (Eigen::Index j = 0; j < n; ++j)
      if (j != i) row.emplace_back((Y.row(i) - Y.row(j)).squaredNorm(), static_cast<int>(j));
    std::partial_sort(row.begin(), row.begin() + k, row.end());
    int same = 0;
    for (int m = 0; m < k; ++m) same += labels[row[m].second] == labels[i];
    total += static_cast<double>(same) / k;
  }
  return total / n;
}

}  // namespace reorient::diagnostics
