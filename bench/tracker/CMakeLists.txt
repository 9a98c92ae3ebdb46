# tracker benchmark
