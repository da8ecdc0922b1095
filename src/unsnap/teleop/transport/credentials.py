"""Who may drive the robot: user/password authentication of the zenoh link and the
access-control rule that only the configured operator may publish hand commands.

zenoh 1.x `usrpwd` authentication: each side presents a user and password, and checks the
other side's against a dictionary file (`user:password` lines). A peer without valid
credentials is refused while the link is being opened (measured on loopback with
eclipse-zenoh 1.10.2: no credentials, refused at InitSyn; a wrong password, refused at
OpenSyn; the peer's `zenoh.open` then times out), so it can neither send nor receive.
On top, the controller's access control (zenoh `access_control`, default deny) lets only
the operator user put on `<namespace>/hand`; every authenticated peer (an operator, a
viewer made with `--viewer`) may subscribe and receive the controller's topics. An
authenticated viewer's hand commands are dropped by zenoh before they reach the
controller's subscriber. usrpwd authenticates; it does not encrypt the link (TLS would).

`make_credentials(folder)` writes one credentials file per station (JSON: user, password,
the dictionary of the peers it accepts, and on the controller the operators allowed to
command), with fresh random passwords, readable by the owner only. Copy the operator's
two files to the operator station.
"""

from __future__ import annotations

import json
import os
import re
import secrets
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from unsnap.errors import ConfigError

_NAME = re.compile(r"^[A-Za-z0-9_\-.]{1,64}$")


def _check_name(name: str, *, field: str, source: str | None = None) -> str:
    if not isinstance(name, str) or not _NAME.match(name):
        raise ConfigError(
            f"{name!r} is not a user name: 1-64 letters, digits, '_', '-' or '.'",
            field=field,
            source=source,
        )
    return name


@dataclass(frozen=True)
class LinkAuth:
    """One station's credentials.

    user, password: what this side presents. dictionary_file: the `user:password` lines
    of the peers this side accepts. operators: the users allowed to publish hand commands
    (the controller's rule; empty on an operator station or a viewer).
    """

    user: str
    password: str
    dictionary_file: Path
    operators: tuple[str, ...] = ()
    source: str | None = None  # the file it was read from, for messages

    def __post_init__(self) -> None:
        _check_name(self.user, field="user", source=self.source)
        if not isinstance(self.password, str) or not self.password or ":" in self.password:
            raise ConfigError(
                "the password must be a non-empty string without ':'",
                field="password",
                source=self.source,
            )
        object.__setattr__(self, "dictionary_file", Path(self.dictionary_file))
        object.__setattr__(self, "operators", tuple(self.operators))
        for i, op in enumerate(self.operators):
            _check_name(op, field=f"operators[{i}]", source=self.source)
        if not self.dictionary_file.is_file():
            raise ConfigError(
                f"the dictionary of accepted peers {str(self.dictionary_file)!r} is not a "
                "file; make the credentials with `unsnap link make-credentials DIR`",
                field="dictionary_file",
                source=self.source,
            )

    @classmethod
    def load(cls, path: str | Path) -> LinkAuth:
        """Read a credentials file written by `make_credentials` (a relative dictionary
        path is taken from the file's folder)."""
        path = Path(path)
        src = str(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            raise ConfigError("no such credentials file", source=src) from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise ConfigError(f"cannot read the credentials: {e}", source=src) from None
        if not isinstance(data, dict):
            raise ConfigError("a credentials file holds one JSON object", source=src)
        for key in ("user", "password", "dictionary_file"):
            if not isinstance(data.get(key), str):
                raise ConfigError("missing, or not a string", field=key, source=src)
        ops = data.get("operators", [])
        if not isinstance(ops, list):
            raise ConfigError("a list of user names", field="operators", source=src)
        dic = Path(data["dictionary_file"])
        if not dic.is_absolute():
            dic = path.parent / dic
        return cls(data["user"], data["password"], dic, tuple(ops), source=src)

    def zenoh_settings(self, namespace: str) -> dict[str, Any]:
        """The zenoh configuration entries (path -> value) for this side."""
        out: dict[str, Any] = {
            "transport/auth/usrpwd": {
                "user": self.user,
                "password": self.password,
                "dictionary_file": str(self.dictionary_file),
            }
        }
        if self.operators:
            out["access_control"] = command_acl(namespace, self.operators)
        return out


def command_acl(namespace: str, operators: tuple[str, ...]) -> dict[str, Any]:
    """The controller's access control: by default nothing passes; any authenticated peer
    may declare subscribers and receive what is published under `namespace`; only
    `operators` may put on `<namespace>/hand`, `<namespace>/estop` and `<namespace>/control`
    (the station page's E-STOP, pause and impedance). (An explicit deny would beat any allow in
    zenoh, so the rule is written as a default deny with allows.)"""
    ns = namespace
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": [
            {
                "id": "operator-commands",
                "permission": "allow",
                "flows": ["ingress"],
                "messages": ["put"],
                "key_exprs": [f"{ns}/hand", f"{ns}/estop", f"{ns}/control"],
            },
            {
                "id": "subscribe",
                "permission": "allow",
                "flows": ["ingress", "egress"],
                "messages": ["declare_subscriber"],
                "key_exprs": [f"{ns}/**"],
            },
            {
                "id": "controller-publishes",
                "permission": "allow",
                "flows": ["egress"],
                "messages": ["put"],
                "key_exprs": [f"{ns}/**"],
            },
        ],
        "subjects": [
            {"id": "operators", "usernames": list(operators)},
            {"id": "authenticated"},  # every peer that got in (usrpwd let it)
        ],
        "policies": [
            {"rules": ["operator-commands"], "subjects": ["operators"]},
            {"rules": ["subscribe", "controller-publishes"], "subjects": ["authenticated"]},
        ],
    }


def _write_private(path: Path, text: str) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(path, 0o600)


def make_credentials(
    folder: str | Path,
    *,
    operator: str = "operator",
    controller: str = "controller",
    viewers: tuple[str, ...] = (),
    overwrite: bool = False,
) -> dict[str, Path]:
    """Write the credentials of a test cell into `folder` (made, owner-only): one JSON file
    per station (`controller.json`, `operator.json`, `viewer-<name>.json`) and the
    dictionaries they check peers against. Returns station name -> credentials file.
    Refuses to overwrite existing credentials unless `overwrite`."""
    names = [controller, operator, *viewers]
    for i, n in enumerate(names):
        _check_name(n, field="--viewer" if i > 1 else ("--controller", "--operator")[i])
    if len(set(names)) != len(names):
        raise ConfigError(f"the station names must differ, got {names}", field="--operator")
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f"{str(folder)!r} is a file, not a folder", field="DIR")
    files = {
        "controller": folder / "controller.json",
        "operator": folder / "operator.json",
        **{f"viewer-{v}": folder / f"viewer-{v}.json" for v in viewers},
    }
    if not overwrite:
        there = [str(p) for p in files.values() if p.exists()]
        if there:
            raise ConfigError(
                f"credentials already there ({', '.join(there)}); give --force to replace them",
                field="DIR",
            )
    folder.mkdir(parents=True, exist_ok=True)
    os.chmod(folder, 0o700)
    pw = {n: secrets.token_urlsafe(24) for n in names}
    # The controller accepts the operator and the viewers; they accept the controller.
    accepts_ctrl = "".join(f"{n}:{pw[n]}\n" for n in (operator, *viewers))
    _write_private(folder / "controller-accepts.txt", accepts_ctrl)
    _write_private(folder / "peers-accept.txt", f"{controller}:{pw[controller]}\n")

    def station(user: str, dictionary: str, operators: list[str]) -> str:
        d: dict[str, Any] = {"user": user, "password": pw[user], "dictionary_file": dictionary}
        if operators:
            d["operators"] = operators
        return json.dumps(d, indent=2) + "\n"

    _write_private(files["controller"], station(controller, "controller-accepts.txt", [operator]))
    _write_private(files["operator"], station(operator, "peers-accept.txt", []))
    for v in viewers:
        _write_private(files[f"viewer-{v}"], station(v, "peers-accept.txt", []))
    return files
