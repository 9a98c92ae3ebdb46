# alarm tests
