"""The bench: accuracy and speed against Clawpack, throughput, stress runs."""
