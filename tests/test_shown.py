"""Rule params as Snakemake's HTML report shows them (edwards.pipeline.shown): a short text
there, the value itself for the rerun trigger (repr), the caption templates (str), JSON and
the job's script (pickle); the figures' targets by number."""

from __future__ import annotations

import json
import pickle
import re

import pytest

from conftest import ROOT
from edwards.figures import specs
from edwards.pipeline.shown import brief, shown


def test_a_shown_param_is_its_value_but_in_the_report():
    caption = shown("**Fig. 1** :math:`P_f`\nmore", "Fig. 1: P_f")
    scene = shown({"n_grains": 600, "theory": {"n_loads": 8}}, "the scene")
    assert f"caption={caption}, scene={scene}" == "caption=Fig. 1: P_f, scene=the scene"
    assert repr(caption) == repr("**Fig. 1** :math:`P_f`\nmore")  # the rerun trigger
    assert repr(scene) == repr({"n_grains": 600, "theory": {"n_loads": 8}})
    assert str(caption) == "**Fig. 1** :math:`P_f`\nmore"  # the caption template
    assert json.loads(json.dumps(scene)) == {"n_grains": 600, "theory": {"n_loads": 8}}
    back = pickle.loads(pickle.dumps(scene))
    assert back == scene and f"{back}" == "the scene"
    assert f"{pickle.loads(pickle.dumps(caption))}" == "Fig. 1: P_f"
    with pytest.raises(TypeError):
        shown(3, "three")


def test_brief_lists_short_mappings_and_counts_long_ones():
    assert brief({"fit": {"seed": 0}, "stress_ratio": 1.0}) == "fit.seed=0, stress_ratio=1.0"
    long = {f"key{i}": i for i in range(40)}
    assert brief(long) == "40 settings (key0, key1, key2, key3, ...)"


def test_every_figure_is_a_target_by_its_number():
    text = (ROOT / "workflow" / "rules" / "figures.smk").read_text()
    block = re.search(r"\nlocalrules:\n((?:    \w+,\n)+)", text).group(1)
    assert block.split() == [f"{specs.short_name(n)}," for n in specs.FIGURES]
    assert [specs.short_name(n) for n in specs.FIGURES] == ["fig1", "fig2", "fig3", "fig4", "fig5"]
