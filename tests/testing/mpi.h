#pragma once

// mpirun for the CLI tests (built with MPI: SAA_MPIEXEC defined).

#include <string>

#ifdef SAA_MPIEXEC
namespace saa::testing {

// The environment of every mpirun here: as root, as CI runs; and no LeakSanitizer report at exit in
// a sanitizer build, where Open MPI's own start-up allocations (in components it has unloaded,
// so no suppression can name them) would otherwise fail every rank. ASan and UBSan stay on.
#define SAA_MPI_ENV \
  "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0 "

// mpirun with more ranks than cores.
inline std::string Mpirun(int ranks) {
  return SAA_MPI_ENV SAA_MPIEXEC " -n " + std::to_string(ranks) + " --oversubscribe --bind-to none ";
}
}  // namespace saa::testing
#endif
