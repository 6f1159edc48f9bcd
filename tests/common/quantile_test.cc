// The one quantile definition (common/quantile.h, nearest rank) and the
// latency histogram that follows it: exact values on small arrays.
#include "pneuma/common/quantile.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "pneuma/common/clock.h"
#include "pneuma/common/latency_stats.h"

namespace pneuma {
namespace {

TEST(Quantile, NearestRankOnSmallArrays) {
  const std::vector<double> one = {7};
  EXPECT_EQ(Quantile(one, 0.0), 7);
  EXPECT_EQ(Quantile(one, 0.5), 7);
  EXPECT_EQ(Quantile(one, 0.99), 7);
  const std::vector<double> four = {40, 10, 30, 20};
  EXPECT_EQ(Quantile(four, 0.0), 10);
  EXPECT_EQ(Quantile(four, 0.25), 10);  // rank ceil(1) = 1
  EXPECT_EQ(Quantile(four, 0.5), 20);   // rank 2: the lower middle, a measured value
  EXPECT_EQ(Quantile(four, 0.51), 30);
  EXPECT_EQ(Quantile(four, 0.99), 40);
  EXPECT_EQ(Quantile(four, 1.0), 40);
  EXPECT_EQ(Quantile({}, 0.5), 0);
  std::vector<double> hundred;
  for (int i = 100; i >= 1; --i) hundred.push_back(i);
  EXPECT_EQ(Quantile(hundred, 0.5), 50);
  EXPECT_EQ(Quantile(hundred, 0.9), 90);
  EXPECT_EQ(Quantile(hundred, 0.99), 99);
  EXPECT_EQ(QuantileRank(0.99, 1000), 990u);
  EXPECT_EQ(QuantileRank(0.5, 7), 4u);
}

TEST(Quantile, InPlaceAndCopyAgree) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> d(0, 1000);
  for (int n : {1, 2, 3, 10, 101, 1000}) {
    std::vector<double> v(n);
    for (double& x : v) x = d(rng);
    for (double q : {0.0, 0.5, 0.9, 0.99, 1.0}) {
      std::vector<double> sorted = v;
      std::sort(sorted.begin(), sorted.end());
      std::vector<double> scratch = v;
      EXPECT_EQ(QuantileInPlace(scratch, q), Quantile(v, q));
      EXPECT_EQ(Quantile(v, q), sorted[QuantileRank(q, v.size()) - 1]);
    }
  }
}

// The rig's and the relay's histogram give the quantile of the samples to its
// 1 us bins: the bin's upper edge of the same nearest-rank sample.
TEST(Quantile, HistogramAgreesWithTheSamples) {
  std::mt19937 rng(5);
  std::exponential_distribution<double> d(1.0 / 80.0);
  std::vector<double> us;
  LatencyHistogram h;
  for (int i = 0; i < 5000; ++i) {
    const double x = d(rng);
    us.push_back(x);
    h.Add(x);
  }
  for (double q : {0.5, 0.9, 0.99}) {
    const double exact = Quantile(us, q);
    EXPECT_EQ(h.Quantile(q), std::min(h.max(), std::floor(exact) + 1)) << q;
  }
}

TEST(Clock, MonotonicInNanoseconds) {
  const std::int64_t a = MonoNs();
  const std::int64_t b = MonoNs();
  EXPECT_GE(b, a);
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  EXPECT_LE(b, static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec);
  EXPECT_GE(MonoSeconds(), static_cast<double>(b) * 1e-9);
}

}  // namespace
}  // namespace pneuma
