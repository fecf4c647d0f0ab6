"""Secrets on disk: a keys folder others can write to is refused, a token file others can read is warned,
and hostile key or token files are one line, not a traceback or a hang."""

from __future__ import annotations

import logging
import os

import pytest

from facegraph.plugins.net import keys
from facegraph.plugins.net.vtubestudio_api import TokenStore

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX permission bits")


@pytest.fixture
def store(tmp_path, monkeypatch):
    monkeypatch.setenv("FACEGRAPH_DATA_DIR", str(tmp_path / "data"))
    keys.new_pair("me")
    return keys.keys_dir()


def test_a_keys_folder_others_may_write_to_is_refused_like_a_readable_secret(store):
    assert keys.secret_pair("me")
    store.chmod(0o777)
    for read in (lambda: keys.secret_pair("me"), lambda: keys.public_key("me"), lambda: keys.new_pair("other")):
        with pytest.raises(keys.KeyStoreError, match="is writable by others \\(mode 777\\).*chmod 700"):
            read()


def test_an_undecodable_key_file_and_a_data_folder_that_is_a_file_are_one_line(store, tmp_path, monkeypatch, cli):
    (store / "junk.key").write_bytes(b"\xff\xfe\x00binary")
    code, out, err = cli("keys", "list")
    assert code == 0 and "junk" in out and "not a key file" in out
    (tmp_path / "file").write_text("")
    monkeypatch.setenv("FACEGRAPH_DATA_DIR", str(tmp_path / "file"))
    code, _, err = cli("keys", "new", "x")
    assert code != 0 and "cannot make the keys folder" in err and "Traceback" not in err


def test_a_token_file_others_can_read_is_warned_and_a_fifo_is_no_token(tmp_path, caplog):
    path = tmp_path / "token.json"
    tokens = TokenStore(path, "facegraph", "facegraph")
    tokens.save("abc")
    assert tokens.load() == "abc"
    path.chmod(0o644)
    with caplog.at_level(logging.WARNING, "facegraph"):
        assert tokens.load() == "abc"
    assert any("is readable by others (mode 644)" in r.getMessage() for r in caplog.records)
    path.unlink()
    os.mkfifo(path)
    assert tokens.load() is None                     # read at once as no token, never blocked on
