"""The docs-table comparison itself: rounding noise passes, a changed result does not."""

from __future__ import annotations

from doc_tables import cell_mismatch


def test_rounding_level_numbers_and_stated_digits() -> None:
    same = (
        (
            "rho 2.392e-13, ||T|| 2.304e-12, predicted 2",
            "rho 1.357e-13, ||T|| 9.1e-12, predicted 2",
        ),
        ("rho 0.9816, ||T|| 1-1.5e-09", "rho 0.9817, ||T|| 1-2.5e-09"),
        ("| 5.58e-02 | 8.82e-08 | 3 |", "| 5.58e-02 | 6.81e-08 | 3 |"),
    )
    for doc, run in same:
        assert cell_mismatch(doc, run, rtol=1e-3, floor=1e-6) is None, (doc, run)
    differ = (
        ("rho 0.9816", "rho 0.9836", "0.9816 vs 0.9836"),
        ("8083 trials", "8084 trials", "8083 vs 8084"),
        ("predicted 2", "predicted to diverge", "words differ"),
        ("| 5.58e-02 |", "| 5.68e-02 |", "5.58e-02 vs 5.68e-02"),
    )
    for doc, run, why in differ:
        found = cell_mismatch(doc, run, rtol=1e-3, floor=1e-6)
        assert found is not None and why in found, (doc, run, found)
