"""Cases of benchmarks/fault_campaign.py, one module per area. Each module has
``CASES: dict[str, Callable[[Path], Row]]``: a case gets a fresh folder of its own, runs bounded
in time, and returns one :class:`~fault_cases.common.Row`."""
