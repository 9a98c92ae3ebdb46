# tracker tests
