# MPI campaigns (mpirun -n K saa campaign): built when CMake finds MPI (Debian's libopenmpi-dev).
add_library(saa_cluster mpi.cc)
add_library(saa::cluster ALIAS saa_cluster)
target_link_libraries(saa_cluster PUBLIC saa::reports PRIVATE MPI::MPI_CXX OpenMP::OpenMP_CXX $<BUILD_INTERFACE:saa_warnings>)
target_include_directories(saa_cluster PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
