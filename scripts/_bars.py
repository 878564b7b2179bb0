"""The performance bars of issue 12, reported by the benchmarks that measure them."""


def report_bar(name: str, value: float, limit: float, unit: str) -> str:
    """One line: the measured value against its upper bar, met or missed by how much."""
    verdict = "met" if value <= limit else f"MISSED by {value / limit - 1.0:.0%}"
    return f"bar: {name} {value:.2f} {unit} (at most {limit:g} {unit}): {verdict}"
