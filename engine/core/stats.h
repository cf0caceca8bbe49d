// Descriptive statistics used by evaluations and diagnostics.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

namespace reorient::stats {

double mean(const std::vector<double>& x);
/// Sample standard deviation (n - 1); 0 for fewer than two values.
double stddev(const std::vector<double>& x);

/// Pearson correlation; NaN when either side has zero variance or sizes differ / < 2.
double pearson(const std::vector<double>& x, const std::vector<double>& y);

/// Ranks 1..n, ties get their average rank.
std::vector<double> ranks(const std::vector<double>& x);

/// Spearman rank correlation (Pearson of the tie-averaged ranks).
double spearman(const std::vector<double>& x, const std::vector<double>& y);

double mean_absolute_error(const std::vector<double>& prediction, const std::vector<double>& target);

struct LinearFit {
  double slope = 0;
  double intercept = 0;
  double r2 = 0;  ///< coefficient of determination of the fit
};
/// Least-squares y = slope * x + intercept.
LinearFit linear_fit(const std::vector<double>& x, const std::vector<double>& y);

/// Values of y grouped by which of `bins` equal-width bins of [lo, hi] x falls in (x == hi goes
/// to the last bin; x outside is dropped).
struct Binned {
  std::vector<double> centre, mean, stddev;
  std::vector<std::size_t> count;
};
Binned bin_by(const std::vector<double>& x, const std::vector<double>& y, double lo, double hi,
              int bins);

/// The one-sample Kolmogorov-Smirnov statistic sup |F_n - F| of `samples` against the CDF `cdf`
/// (0 for no samples). With n samples, D > 1.63 / sqrt(n) rejects at the 1 % level.
double ks_statistic(std::vector<double> samples, const std::function<double(double)>& cdf);

}  // namespace reorient::stats
