"""Benchmarks run by `olistvrp perf NAME`; one module each."""
