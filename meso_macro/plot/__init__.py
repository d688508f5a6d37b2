"""Figures: ``plot(paths: list[Path], outdir: Path) -> list[Path]`` per stage (matplotlib, Agg, PNG)."""
