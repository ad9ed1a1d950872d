"""Bad inputs of the ONNX export and of loading an export: no file is lost, a
changed file is refused, every error names the file and what is wrong."""

import json
import shutil
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("onnxruntime")
onnx = pytest.importorskip("onnx")

from wmr_gym.cli import main  # noqa: E402
from wmr_gym.controllers.onnx_policy import METADATA_KEY, OnnxPolicy, graph_digest  # noqa: E402
from wmr_gym.sb3 import load_agent  # noqa: E402
from wmr_gym.sb3.export import export_onnx  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SAC = ROOT / "agents" / "pretrained" / "sac_s0"


@pytest.fixture(scope="module")
def agent():
    return load_agent(SAC)


@pytest.fixture(scope="module")
def exported(agent, tmp_path_factory):
    return export_onnx(agent, tmp_path_factory.mktemp("export") / "sac.onnx")


def test_a_file_of_the_users_is_never_overwritten(agent, tmp_path, refusal):
    notes = tmp_path / "user_notes.onnx"
    notes.write_text("my notes")
    refusal("export", "path: a text file of the user's", lambda: export_onnx(agent, notes),
            "is not an export of wmr-gym .* not overwritten")
    assert notes.read_text() == "my notes"
    folder = tmp_path / "folder.onnx"
    folder.mkdir()
    refusal("export", "path: a folder", lambda: export_onnx(agent, folder), "not a plain file")
    refusal("export", "path: no .onnx suffix", lambda: export_onnx(agent, tmp_path / "a.zip"),
            "must end in .onnx")
    refusal("export", "path: in a missing folder",
            lambda: export_onnx(agent, tmp_path / "none" / "a.onnx"), "no folder")


def test_a_failed_export_keeps_the_earlier_one(agent, exported, tmp_path):
    previous = shutil.copy(exported, tmp_path / "previous.onnx")
    before = Path(previous).read_bytes()

    def fail(tmp):
        raise RuntimeError("the check failed")

    with pytest.raises(RuntimeError, match="the check failed"):
        export_onnx(agent, previous, check=fail)
    assert Path(previous).read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["previous.onnx"]  # no temporary left
    export_onnx(agent, previous)  # an earlier export is replaced
    assert OnnxPolicy(previous).name == "sac_s0"


def test_the_command_keeps_the_earlier_export_when_the_actions_differ(exported, tmp_path,
                                                                       capsys, refusal):
    previous = Path(shutil.copy(exported, tmp_path / "previous.onnx"))
    before = previous.read_bytes()
    assert main(["export", str(SAC), "--tolerance", "1e-30", "--out", str(previous)]) == 1
    err = capsys.readouterr().err
    assert "nothing written" in err and "is as it was" in err
    refusal.record("wmr-gym export", "--tolerance 1e-30 --out an earlier export", err)
    assert previous.read_bytes() == before
    notes = tmp_path / "user_notes.onnx"
    notes.write_text("my notes")
    for args, given, match in [
            (["--out", str(notes)], "--out a text file of the user's", "not an export"),
            (["--out", str(tmp_path / "x.txt")], "--out x.txt", "--out: must end in .onnx")]:
        with pytest.raises(SystemExit) as info:
            main(["export", str(SAC), *args])
        err = capsys.readouterr().err.strip().splitlines()[-1]
        assert info.value.code == 2 and match in err, err
        refusal.record("wmr-gym export", given, err)
    assert notes.read_text() == "my notes"


def test_the_digest_ignores_the_metadata_and_nothing_else(exported):
    model = onnx.load(str(exported))
    digest = graph_digest(exported.read_bytes())
    assert json.loads(model.metadata_props[0].value)["graph_sha256"] == digest
    model.metadata_props[0].value = "{}"
    assert graph_digest(model.SerializeToString()) == digest
    model.producer_name = "someone else"
    assert graph_digest(model.SerializeToString()) != digest


def test_a_byte_flipped_anywhere_in_the_graph_is_refused(exported, tmp_path, refusal):
    data = exported.read_bytes()
    end = data.index(METADATA_KEY.encode())  # the metadata entry comes last
    flipped = tmp_path / "flipped.onnx"
    for k, at in enumerate(range(0, end - 40, max(1, (end - 40) // 25))):
        damaged = bytearray(data)
        damaged[at] ^= 0x01
        flipped.write_bytes(bytes(damaged))
        message = refusal("OnnxPolicy", f"a byte flipped at {at}" if k == 12 else None,
                          lambda: OnnxPolicy(flipped),
                          "changed after export|not a loadable ONNX|not a well-formed")
        assert str(flipped) in message


@pytest.mark.parametrize("value, given, match", [
    ("{not json", "metadata not JSON", "is not JSON"),
    ("[1, 2]", "metadata a list", "must be a JSON object, got list"),
    ('{"name": 3}', "name a number", "wmr_gym.name must be str, got int"),
    ('{"env_kwargs": [1]}', "env_kwargs a list", "wmr_gym.env_kwargs must be dict, got list"),
    ('{"env_id": null}', "env_id null", "wmr_gym.env_id must be str, got NoneType"),
    ('{"prior": "kanayama"}', "prior a string", "wmr_gym.prior must be dict, got str"),
    ('{"prior": {"law": "pid"}}', "prior an unknown law", "wmr_gym.prior: LawPrior.law"),
    ('{"prior": {"law": "kanayama", "scale": 5}}', "prior out of range",
     "wmr_gym.prior: LawPrior.scale"),
])
def test_metadata_of_the_wrong_kind_is_named(exported, tmp_path, refusal, value, given, match):
    model = onnx.load(str(exported))
    model.metadata_props[0].value = value
    path = tmp_path / "meta.onnx"
    onnx.save(model, str(path))
    message = refusal("OnnxPolicy", given, lambda: OnnxPolicy(path), match)
    assert str(path) in message


def test_a_graph_of_the_users_own_runs_with_the_defaults(exported, tmp_path):
    model = onnx.load(str(exported))
    del model.metadata_props[:]
    path = tmp_path / "mine.onnx"
    onnx.save(model, str(path))
    policy = OnnxPolicy(path)
    assert policy.name == "mine" and policy.env_kwargs == {}
