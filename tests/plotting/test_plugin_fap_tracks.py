"""fap-tracks: the lines are the utterance's FAP values over its frame times, one label per
phoneme, the legend names the FAPs; and the picture against its baseline."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.view.plugin import PluginParamError, load_plugin
from workbench.view.plugin import run_plugin as run
from workbench.view.render import layer_image

SIZE = (800, 400)


@pytest.fixture(scope="module")
def plugin():
    return load_plugin("fap-tracks")


def test_tracks_are_the_utterance_values(plugin, session_a):
    from workbench.speech.say import say

    layer = run(plugin, session_a, faps="3,5")
    utt = say(session_a.model, "Bob may pay Pam")
    tracks = layer.meshes[0].dataset
    fap = np.asarray(tracks.point_data["FAP"])
    assert layer.meshes[0].categories == {1: "3 open_jaw", 2: "5 raise_b_midlip"}
    n = len(utt.times_ms)
    # the chart's y is an affine image of the values: recover it from the first track
    y3 = np.asarray(tracks.points)[:n, 1]
    y5 = np.asarray(tracks.points)[n:2 * n, 1]
    assert (fap[:n] == 1).all() and (fap[n:2 * n] == 2).all()
    v3, v5 = utt.values[:, 3], utt.values[:, 5]
    scale = (y3[np.argmax(v3)] - y3[np.argmin(v3)]) / (v3.max() - v3.min())
    assert np.allclose(y5 - y3, scale * (v5 - v3), atol=1e-6 * session_a.model.size)
    x = np.asarray(tracks.points)[:n, 0]
    assert np.allclose(np.diff(x), np.diff(x)[0])  # frames equally spaced in time
    speech = [u for u in utt.units if not u.is_pause]
    assert len(layer.labels[1].texts) == len(speech)
    assert layer.labels[1].texts[0] == "b\n1"
    assert layer.table == utt.phoneme_rows()


def test_bad_fap_list_names_the_parameter(plugin, session_a):
    with pytest.raises(PluginParamError, match="parameter faps"):
        run(plugin, session_a, faps="3,nope")
    with pytest.raises(PluginParamError, match="1 to 9 FAPs"):
        run(plugin, session_a, faps=",".join(str(f) for f in range(3, 14)))


def test_renders_english_compare(plugin, session_a, image_regression):
    layer = run(plugin, session_a, compare=True)
    assert layer.n_viewports == 2
    image_regression("fap-tracks-generic-a-compare",
                     layer_image(layer, session_a.models, SIZE, "front"))


def test_renders_mandarin(plugin, session_a, image_regression):
    layer = run(plugin, session_a, text="爸爸妈妈不怕", lang="zh")
    assert layer.titles == ["co-articulated: ba4 ba4 ma1 ma1 bu4 pa4"]
    assert "I1" in layer.labels[1].texts[0]
    image_regression("fap-tracks-generic-a-zh", layer_image(layer, session_a.models, (600, 400),
                                                            "front"))
