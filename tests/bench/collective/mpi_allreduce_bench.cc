// OpenMPI yardstick for wla3_bench_allreduce: MPI_Allreduce (float sum, in place) with the
// same sizes, the same timing (median per-iteration time on rank 0, ~`seconds` per
// size after warm-up) and the same preallocated, touched buffer.
//
//   mpirun --allow-run-as-root --oversubscribe -np 2 wla3_bench_mpi_allreduce [sizes] [seconds]
#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, world = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &world);
  std::string sizes_arg = argc > 1 ? argv[1] : "4096,65536,1048576,4194304,16777216,67108864";
  const double seconds = argc > 2 ? std::stod(argv[2]) : 0.5;
  std::vector<size_t> sizes;
  for (size_t pos = 0; pos < sizes_arg.size();) {
    size_t next = sizes_arg.find(',', pos);
    if (next == std::string::npos) next = sizes_arg.size();
    sizes.push_back(std::stoull(sizes_arg.substr(pos, next - pos)));
    pos = next + 1;
  }
  const size_t max_bytes = *std::max_element(sizes.begin(), sizes.end());
  std::vector<float> buf(max_bytes / sizeof(float), 1.0f);
  std::vector<double> times;
  for (size_t bytes : sizes) {
    const int n = static_cast<int>(bytes / sizeof(float));
    for (int i = 0; i < 2; ++i)
      MPI_Allreduce(MPI_IN_PLACE, buf.data(), n, MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD);
    double t0 = MPI_Wtime();
    for (int i = 0; i < 3; ++i)
      MPI_Allreduce(MPI_IN_PLACE, buf.data(), n, MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD);
    const double per = (MPI_Wtime() - t0) / 3;
    int iters = static_cast<int>(std::clamp(seconds / per, 3.0, 20000.0));
    MPI_Bcast(&iters, 1, MPI_INT, 0, MPI_COMM_WORLD);
    times.clear();
    for (int i = 0; i < iters; ++i) {
      buf[0] = 1.0f;
      const double a = MPI_Wtime();
      MPI_Allreduce(MPI_IN_PLACE, buf.data(), n, MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD);
      times.push_back((MPI_Wtime() - a) * 1e6);
    }
    std::sort(times.begin(), times.end());
    const double median_us = times[times.size() / 2];
    const double algbw = bytes / (median_us * 1e-6) / 1e9;
    const double busbw = algbw * 2.0 * (world - 1) / world;
    if (rank == 0) {
      std::printf("size_bytes=%zu iters=%d time_us=%.2f algbw_GBps=%.4f busbw_GBps=%.4f\n", bytes,
                  iters, median_us, algbw, busbw);
      std::fflush(stdout);
    }
  }
  MPI_Finalize();
  return 0;
}
