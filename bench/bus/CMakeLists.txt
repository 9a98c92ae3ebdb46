# bus benchmark
