# Flying runs: records, blocks, shards and ranges, the executor interface with this process's
# threads (and MPI ranks, below), one journal for campaigns and estimates, atomic output files
# and the tool's versions.

# The commit saa is built from, refreshed at every build.
add_custom_target(saa_git_commit
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/git_commit.cc
          -P ${PROJECT_SOURCE_DIR}/cmake/GitCommit.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/git_commit.cc
  COMMENT "Reading the git commit")
add_library(saa_runner record.cc cause.cc ranges.cc executor.cc campaign.cc journal.cc output_file.cc versions.cc
  ${CMAKE_CURRENT_BINARY_DIR}/git_commit.cc)
add_dependencies(saa_runner saa_git_commit)
add_library(saa::runner ALIAS saa_runner)
target_link_libraries(saa_runner PUBLIC saa::sampler saa::engine nlohmann_json::nlohmann_json
  PRIVATE saa::avoiders Boost::headers OpenMP::OpenMP_CXX $<BUILD_INTERFACE:saa_warnings>)
target_sources(saa_runner PUBLIC FILE_SET HEADERS BASE_DIRS ${PROJECT_SOURCE_DIR}
  FILES campaign.h cause.h executor.h journal.h output_file.h ranges.h record.h versions.h)
set_target_properties(saa_runner PROPERTIES EXPORT_NAME runner)
target_compile_definitions(saa_runner PRIVATE SAA_VERSION="${PROJECT_VERSION}")

# MPI ranks as an executor (mpirun -n K saa campaign|estimate): built when CMake finds MPI
# (Debian's libopenmpi-dev).
if(MPI_CXX_FOUND)
  add_library(saa_runner_mpi mpi.cc)
  add_library(saa::runner_mpi ALIAS saa_runner_mpi)
  target_link_libraries(saa_runner_mpi PUBLIC saa::runner PRIVATE MPI::MPI_CXX $<BUILD_INTERFACE:saa_warnings>)
endif()
