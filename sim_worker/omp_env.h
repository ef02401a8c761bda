#pragma once
// OpenMP waiting policy for processes that step many small environments in lockstep.
//
// libgomp's default lets idle threads spin at every barrier. On a machine whose cores are shared
// with other processes (here: 2 cores, LibTorch builds and trainers beside us) a spinning thread
// steals the core its partner needs and a lockstep step of ~0.1 ms stalls for a scheduler slice:
// measured 0.04x the single-thread rate with 2 threads, 1.0x with OMP_WAIT_POLICY=passive
// (docs/bench_sim.md). libgomp reads the variable when it is loaded, so the process re-executes
// itself once with it set. A value the user set is never overridden.
namespace fdp::sim {

// Call right after fdp::runtime::prepare_process in main(). May re-exec (same argv).
void prefer_passive_openmp_wait(char** argv);

}  // namespace fdp::sim
