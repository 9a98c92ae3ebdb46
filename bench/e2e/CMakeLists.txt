# End-to-end latency and CPU per node.
