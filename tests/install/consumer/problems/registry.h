#pragma once
// The consumer's own problems/registry.h: if Pneuma's installed headers were
// reachable as "problems/registry.h", this one would be picked up instead.
#error "a consumer's own problems/registry.h was included: Pneuma's headers clash with it"
