"""Issue 13 §1 in real Chromium: labels made at a smaller sample survive a restart with the
README's `grasplab serve` command, show as labeled, and the page says why the sample and
seed are what they are.

The server runs the README's command as written, plus ``--port`` and ``--db`` (one store for
both runs), ``--host 127.0.0.1`` (a test binds no public address) and ``--max-points``
(a decimated cloud, for SwiftShader). It plans at the README's default sample (10,000).
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from labeling.store import LabelStore
from tests.app.browser import running_server
from tests.app.ui import (
    LOAD_TIMEOUT_MS,
    click,
    fill,
    goto,
    input_values,
    new_page,
    sign_in,
    wait_for_input_value,
)

pytestmark = pytest.mark.browser
README = Path(__file__).resolve().parents[2] / "README.md"
TEST_ARGS = ("--host", "127.0.0.1", "--max-points", "20000")
LABELING_SAMPLE, LABELING_SEED = 1_000, 3
N_LABELS = 3
KEY_RE = re.compile(r"edge:\d+,\d+:\d+,\d+")


def readme_serve() -> tuple[list[str], str, str]:
    """The README's `grasplab serve` line: (its arguments after `serve`, the scene, the token)."""
    lines = [line for line in README.read_text().splitlines() if line.startswith("grasplab serve ")]
    assert len(lines) == 1, lines
    args = shlex.split(lines[0].split("#")[0])[2:]
    return args, args[args.index("--scene") + 1], args[args.index("--labeling-token") + 1]


def text_shown(page, text: str) -> None:
    page.get_by_text(text).first.wait_for(timeout=LOAD_TIMEOUT_MS)


def selected_key(page) -> str:
    keys = [v for v in input_values(page) if KEY_RE.fullmatch(v)]
    assert len(keys) == 1, keys
    return keys[0]


def test_labels_at_a_smaller_sample_show_after_the_readme_restart(browser, tmp_path: Path) -> None:
    args, scene, token = readme_serve()
    db = tmp_path / "labels.sqlite"
    serve_args = (*args, "--db", str(db), *TEST_ARGS)
    labeled: list[str] = []

    with running_server(*serve_args) as (url, _):
        page = new_page(browser)
        try:
            goto(page, url)
            sign_in(page, "ada", token)
            text_shown(page, "Sample 10,000 · seed 0: the server's settings")
            # The line under Re-plan echoes what the server has in the boxes (ui.SETTLE_MS says
            # why a typed value can fail to reach it).
            fill(page, "Sample size", f"{LABELING_SAMPLE:,}")
            text_shown(page, f"Typed: sample {LABELING_SAMPLE:,} · seed 0.")
            fill(page, "Seed", str(LABELING_SEED))
            text_shown(page, f"Typed: sample {LABELING_SAMPLE:,} · seed {LABELING_SEED}.")
            click(page, "Re-plan")
            text_shown(page, f"showing {LABELING_SAMPLE:,} of {LABELING_SAMPLE:,}")
            text_shown(page, f"Sample {LABELING_SAMPLE:,} · seed {LABELING_SEED}: your Re-plan.")
            click(page, "Next")
            page.wait_for_function(
                "re => [...document.querySelectorAll('input')].some(i => new RegExp(re).test(i.value))",
                arg=KEY_RE.pattern + "$", timeout=LOAD_TIMEOUT_MS, polling=250,
            )
            for n in range(N_LABELS):
                key = selected_key(page)
                labeled.append(key)
                click(page, "2 Perfect")  # then the selection moves on to the next unlabeled
                text_shown(page, f"· {n + 1} labeled")
                page.wait_for_function(
                    "k => ![...document.querySelectorAll('input')].some(i => i.value === k)", arg=key,
                    timeout=LOAD_TIMEOUT_MS, polling=250,
                )
            left_at = selected_key(page)
        finally:
            page.context.close()
    with LabelStore(db, create=False) as store:
        stored = store.current_labels(scene)
    assert sorted(stored) == sorted(labeled) and len(set(labeled)) == N_LABELS

    from tests.app.ui import ranked_keys_of

    at_server_sample = set(ranked_keys_of(scene, 10_000))
    outside = [key for key in labeled if key not in at_server_sample]
    assert outside, "every label is in the 10,000 sample anyway: the restart would test nothing"

    with running_server(*serve_args) as (url, _):
        page = new_page(browser)
        try:
            goto(page, url)
            # Before anyone signs in: the server's sample, joined with every label.
            total = 10_000 + len(outside)
            text_shown(page, f"showing {total:,} of {total:,} · {N_LABELS} labeled")
            text_shown(page, "Sample 10,000 · seed 0: the server's settings")
            text_shown(page, "every label shows")
            # ada signs in: back at her sample and seed, with the page saying so.
            sign_in(page, "ada", token)
            text_shown(page, f"Sample {LABELING_SAMPLE:,} · seed {LABELING_SEED}: where ada left off "
                             "(the server starts at 10,000 · seed 0)")
            text_shown(page, f"showing {LABELING_SAMPLE:,} of {LABELING_SAMPLE:,} · {N_LABELS} labeled")
            wait_for_input_value(page, f"{LABELING_SAMPLE}")
            wait_for_input_value(page, left_at)  # and on the candidate she left
        finally:
            page.context.close()
