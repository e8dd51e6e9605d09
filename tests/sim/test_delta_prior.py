"""`easyq simulate --delta-prior-max`: the learned delta's prior U[0, X] (default 3, unchanged)."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui import simulate
from easyq_tui.cli import main as cli_main


def _learn_spec(**kw) -> simulate.RunSpec:
    (spec,) = [s for s in simulate.plan("unknown-delta", ["lds"], ["information"], ["weak"], 1, 1,
                                        pool_size=30, n_samples=40, **kw)
               if s.variant == "learn"]
    return spec


def test_the_prior_max_reaches_the_sampler() -> None:
    assert _learn_spec().delta_prior_max == 3.0  # the default is the documented prior
    wide, narrow = _learn_spec(delta_prior_max=30.0), _learn_spec(delta_prior_max=0.5)
    assert wide.delta_prior_max == 30.0
    # After one answer the learned delta's posterior mean stays inside its prior.
    assert simulate.run_one(narrow).delta_mean[0] <= 0.5
    assert simulate.run_one(wide).delta_mean[0] > 3.0  # would be clipped at 3 otherwise
    assert simulate.run_one(wide).delta_prior_max == 30.0
    assert np.isfinite(simulate.run_one(wide).alignment[0])


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_a_bad_prior_max_is_one_line_exit_2(tmp_path, capsys, value) -> None:
    code = cli_main(["simulate", "--experiment", "unknown-delta", "--scene", "lds", "--users", "1",
                     "--queries", "1", "--pool", "30", "--delta-prior-max", value,
                     "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "--delta-prior-max" in err and "\n" not in err
    assert not (tmp_path / "out").exists()
