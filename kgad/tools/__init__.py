"""Developer tools beside the pipeline: the scripted probe, the boundary sweep, the benchmarks."""
