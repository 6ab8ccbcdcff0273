"""cfpath benchmarks: each module has ``main(argv=None) -> dict`` that prints a table and writes JSON to results/."""
