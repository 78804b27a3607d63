"""Benchmarks: where a cell's time goes (cell), the learners' speed (learners), a sweep's throughput (sweep)."""
