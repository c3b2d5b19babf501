#pragma once

// Linking tests/testing/counting_new.cc into a test binary replaces the global operator new with
// one that counts every allocation (STYLE: hot loops must not touch the heap).

#include <atomic>

namespace saa::testing {
/// Allocations through operator new since the program started.
long Allocations();
}  // namespace saa::testing
