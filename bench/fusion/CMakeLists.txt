# fusion benchmark
