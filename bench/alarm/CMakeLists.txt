# alarm benchmark
