#pragma once
// What `pneuma sysid --out FILE` writes.
//
// parametric: a params file for `model.params_file` (problems/problem_file.cc):
//   the nine constants c2..c9, cg as a flat YAML mapping, with comment lines
//   (source logs, 1-sigma, held-out errors, the logged volume to use as
//   model.volume_cm3). A problem file loads it with
//     model: {kind: parametric, params_file: params.yaml, volume_cm3: 5.0}
// thinplate: `model.params_file` only carries parametric constants, so the
//   thin-plate result is a problem file (a fragment that LoadProblemFile
//   accepts on its own, based on chamber-thinplate):
//     problem: chamber-thinplate
//     model:
//       kind: thinplate
//       volume_cm3: <logged volume + fitted dead volume>
//       thinplate: {a_seal, delta, valve: {a_max, a_leak, b, k, u0}, gas: {...}}
//     supply: {pc_kPa, pr_kPa}     # the mean logged supply and room pressures
//   Plan with it directly (`pneuma solve fit.yaml ...`) or copy its model:
//   block into another problem file.
#include <string>
#include <vector>

#include "pneuma/models/chamber.h"
#include "pneuma/models/parametric.h"
#include "pneuma/runners/sysid/fit_data.h"

namespace pneuma::sysid {

/// Text of the parametric params file. `comments` become leading '# ' lines.
std::string ParametricParamsYaml(const ParametricParams& params, const std::vector<std::string>& comments);

/// Text of the thin-plate problem file; volume_cm3 is the effective volume.
std::string ThinPlateProblemYaml(const ThinPlateParams& params, double volume_cm3, double pc_kpa, double pr_kpa,
                                 const std::vector<std::string>& comments);

/// Writes text to path whole or not at all (creating parent directories;
/// common/output_file.h: force replaces a regular file only); throws
/// std::runtime_error naming the path and the reason.
void WriteTextFile(const std::string& path, const std::string& text, bool force = false);

}  // namespace pneuma::sysid
