"""`rbfanalysis audit`: table, JSON contract, Markdown output."""

import json

from rbfanalysis.cli import main


def test_audit_json(capsys):
    assert main(["audit", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)  # one JSON object, nothing else
    ids = {e["id"]: e for e in out["equations"]}
    for required in ["4", "5", "6", "7", "8", "9", "10", "15", "16", "17", "18", "20", "21", "26",
                     "36", "37", "43", "44", "45", "46", "47", "48", "50", "52", "53", "54", "55",
                     "56", "57", "58"]:
        assert ids[required]["status"] in ("consistent", "inconsistent")
    assert ids["9"]["status"] == "inconsistent"
    assert ids["9"]["difference"] != "0"


def test_audit_table_and_markdown(tmp_path, capsys):
    assert main(["audit", "--out", str(tmp_path / "out")]) == 0
    text = capsys.readouterr().out
    assert "inconsistent" in text and "equations audited" in text
    md = (tmp_path / "out" / "audit.md").read_text()
    assert md.startswith("| eq. | status |") and "| (9) | inconsistent |" in md


def test_out_that_is_a_file_is_bad_input(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["audit", "--out", str(f)]) == 2
    assert "--out" in capsys.readouterr().err


def test_unknown_command_exits_2(capsys):
    assert main(["no-such-command"]) == 2
