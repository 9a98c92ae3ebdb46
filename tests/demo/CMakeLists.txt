# The README's demo (deploy/run-local.sh) and its outputs.
