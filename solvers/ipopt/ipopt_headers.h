#pragma once
// The one place that includes Ipopt's headers (internal to solvers/ipopt/).
// Ipopt 3.11's headers trip -Wunused-parameter when not on a system include path;
// silence it here only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>
#pragma GCC diagnostic pop
