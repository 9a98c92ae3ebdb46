# sim benchmark
