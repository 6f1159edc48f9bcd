// What the UDP loop reports of a streamed target besides pressures
// (docs/reference-channel.md, "What the controller reports"): the latency
// from each target change to the first command computed from it, and the
// joint torques of a torque stream.
#include "pneuma/runners/loops/stream_metrics.h"

#include <gtest/gtest.h>

#include <memory>

namespace pneuma {
namespace {

std::unique_ptr<ReferenceMessage> Hold(int n_act, double t_start, double value, std::uint8_t mode = kReferenceModePressure) {
  auto m = std::make_unique<ReferenceMessage>();
  m->header.n_act = static_cast<std::uint16_t>(n_act);
  m->mode = mode;
  m->t_start = t_start;
  m->dt = 0.1;
  m->n_points = 3;
  for (int i = 0; i < 3 * n_act; ++i) m->values[i] = (mode == kReferenceModeTorque && i % 2 == 1) ? 3e5 : value;
  return m;
}

TEST(StreamMetrics, ReactionLatencyCountsFromEachChangeToTheFirstCommandThatKnowsIt) {
  ReferenceStream stream(1, TorqueMapping{});
  StreamMetrics m(stream, TorqueMapping{}, 1, 100);
  stream.Apply(*Hold(1, 0.0, 2e5), 0.0, false, 0, 0, 1'000'000);   // 1: starts the stream
  m.OnReply(1, 2'000'000);
  stream.Apply(*Hold(1, 0.1, 4e5), 0.1, false, 0, 0, 10'000'000);  // 2: a change
  m.OnReply(1, 12'000'000);                                         // still from the old target
  stream.Apply(*Hold(1, 0.2, 4e5), 0.2, false, 0, 0, 13'000'000);  // 3: the same future
  m.OnReply(3, 14'000'000);                                         // knows 2 and 3: 4 ms after 2
  stream.Apply(*Hold(1, 0.3, 1e5), 0.3, false, 0, 0, 20'000'000);  // 4: a change
  stream.Apply(*Hold(1, 0.4, 3e5), 0.4, false, 0, 0, 21'000'000);  // 5: another
  m.OnReply(5, 22'500'000);                                         // both at once: 2.5 and 1.5 ms
  m.OnReply(5, 30'000'000);                                         // not counted again
  const StreamTrackingSummary s = m.Summarize();
  EXPECT_EQ(s.target_changes, 3u);
  EXPECT_EQ(s.changes_reacted, 3u);
  EXPECT_DOUBLE_EQ(s.reaction_ms_p50, 2.5);
  EXPECT_DOUBLE_EQ(s.reaction_ms_max, 4.0);
  EXPECT_FALSE(s.torque);
  EXPECT_TRUE(s.torque_rmse_Nm.empty());
  EXPECT_FALSE(s.ToJson().contains("torque_rmse_Nm"));
}

TEST(StreamMetrics, TorqueErrorIsTheJointModelsTorqueFromTheMeasuredPressures) {
  const TorqueMapping joint{6.8e-5, 0.01};
  ReferenceStream stream(4, joint);
  StreamMetrics m(stream, joint, 4, 10);
  const double p_des[4] = {3.5e5, 2.5e5, 3e5, 3e5};
  const double p[4] = {3.4e5, 2.6e5, 3e5, 3e5};
  m.OnTick(p, p_des, 0);  // a pressure stream so far: no torque figures
  stream.Apply(*Hold(4, 0.0, 0.05, kReferenceModeTorque), 0.0, false, 0, 0, 0);
  m.OnTick(p, p_des, 0);
  m.OnTick(p, p_des, 0b0100);  // joint 1 has a bad muscle: skipped
  const StreamTrackingSummary s = m.Summarize();
  ASSERT_TRUE(s.torque);
  ASSERT_EQ(s.torque_rmse_Nm.size(), 2u);
  // (1e5 - 0.8e5) Pa x A r_p, twice; joint 1 has no error.
  EXPECT_NEAR(s.torque_rmse_Nm[0], 2e4 * 6.8e-5 * 0.01, 1e-12);
  EXPECT_NEAR(s.torque_max_error_Nm[0], 2e4 * 6.8e-5 * 0.01, 1e-12);
  EXPECT_DOUBLE_EQ(s.torque_rmse_Nm[1], 0.0);
  EXPECT_TRUE(s.ToJson().contains("torque_rmse_Nm"));
}

}  // namespace
}  // namespace pneuma
