#pragma once
// `pneuma excite`: runs an identification experiment through any driver (the
// simulated rig or a real one) by playing the controller's side of the wire
// protocol (docs/wire-protocol.md): bind, wait for the driver's HELLO, answer it
// through ProtocolSession, then answer every STATE with a COMMAND carrying the
// plan's command for that tick, and log the samples.
//
// Timing: the plan (excitation.h) is sampled at the driver's HELLO rate and
// indexed by plant time since the run's first STATE, k = round((t - t_first)
// * rate); missed ticks therefore skip plan samples rather than shift the
// plan. After the plan, every actuator is vented (u_safe, -1 V) for
// vent_ticks ticks, then the logs are written and Run returns.
//
// Log rows (log_csv.h): one per accepted (newer) STATE during the plan, per
// actuator: t = the session's plant time, the readings of that STATE, and
// u = the command sent in answer to it, i.e. the command applied over the
// interval that STARTS at the sample (the rig's own log uses the same
// convention). Rows are left out, leaving a gap that the fits do not bridge,
// when the actuator's sensor data are bad (it is commanded u_safe), when the
// STATE is stale (flag bit 1), and the previous row is removed when the next
// STATE reports the driver's safe mode (flag bit 0: the driver applied its own
// safe value over that interval, not the logged command).
//
// Moving pistons: the protocol cannot move a piston, so "while the piston is
// moved" means a driver whose pistons move by themselves or by their load: on
// a hand-mode rig (`pneuma rig --mode hand`, muscle pairs on joints) the
// excited muscles swing their joints, and the logs carry the moving v, v_dot
// (each actuator gets its own seed, so antagonists do not cancel). The
// parametric fit then identifies c5, c6 and the thin-plate fit the dead volume.
//
// Link: excite is a controller like `pneuma mpc`: the run lease (another
// driver's HELLO during the run gets FAULT 5), the plausibility drops and,
// with key_file, authentication protect the experiment; at its end (and on
// a failure) the driver gets the all-safe COMMAND and FAULT 6, which ends a
// lockstep rig's run.
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "pneuma/hardware/protocol/peer_address.h"
#include "pneuma/runners/sysid/excitation.h"

namespace pneuma::sysid {

struct ExciteOptions {
  bool force = false;  ///< the logs may replace regular files
  std::string listen = "udp://127.0.0.1:0";  ///< the controller socket (port 0: ephemeral)
  ExcitationSettings plan;   ///< actuator i uses seed plan.seed + i
  int n_act = 1;             ///< actuators, must equal the driver's
  double rate_hz = 200.0;    ///< rate sent in HELLO replies [Hz] (the plan uses the driver's)
  double hello_timeout_s = 30.0;  ///< give up waiting for a driver's HELLO [s]
  double idle_timeout_s = 5.0;    ///< a run with no datagram for this long ends with an error [s]
  int vent_ticks = 20;       ///< ticks of u_safe after the plan
  double u_safe = -1.0;      ///< vent command [V]
  std::string out;           ///< CSV path; with n_act > 1, STEM_XX.EXT per actuator
  std::string key_file;      ///< authenticate the link with this key (empty: no key)
  const std::atomic<bool>* stop = nullptr;  ///< optional external stop (tests, embedding)
  bool quiet = false;        ///< no progress lines on stderr
};

struct ExciteSummary {
  std::string listen;                ///< the bound address, udp://A.B.C.D:PORT
  double driver_rate_hz = 0;
  std::size_t plan_ticks = 0;
  std::uint64_t states = 0;          ///< newer STATEs accepted
  std::uint64_t rows = 0;            ///< rows per actuator file (the most of any actuator)
  std::uint64_t skipped_bad = 0;     ///< actuator samples with bad sensor data
  std::uint64_t skipped_stale = 0;   ///< stale STATEs
  std::uint64_t removed_safe_mode = 0;  ///< rows removed after a driver safe-mode STATE
  std::uint64_t missed_ticks = 0;    ///< plan ticks without a STATE (seq jumps)
  std::uint64_t duplicates = 0;      ///< duplicate / older STATEs answered again
  std::uint64_t faults_received = 0;
  std::uint64_t dropped = 0;         ///< datagrams the session dropped
  std::uint64_t unauthenticated = 0; ///< ... of which with a key: no valid tag
  std::uint64_t hellos_busy = 0;     ///< another driver's HELLO during the live run (FAULT 5)
  std::uint64_t runs = 0;            ///< HELLOs accepted (a second one restarts the experiment)
  std::vector<std::string> files;    ///< the logs written
};

/// Output files for `out` and n_act: out itself for one actuator, else
/// STEM_00.EXT, STEM_01.EXT, ...
std::vector<std::string> ExciteOutputPaths(const std::string& out, int n_act);

class ExciteController {
 public:
  /// Validates the options and binds the socket; throws std::invalid_argument
  /// (bad options, naming them) or std::runtime_error (bind failed).
  explicit ExciteController(const ExciteOptions& options);
  ~ExciteController();
  ExciteController(const ExciteController&) = delete;
  ExciteController& operator=(const ExciteController&) = delete;

  PeerAddress local_address() const;

  /// Runs the experiment and writes the logs. Throws std::runtime_error when no
  /// driver says HELLO in time, the driver falls silent, or the stop flag is
  /// raised before the plan ends (logs recorded so far are written first and
  /// named in the message).
  ExciteSummary Run();

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace pneuma::sysid
