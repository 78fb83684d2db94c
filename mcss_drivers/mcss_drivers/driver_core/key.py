"""The motion cards' HMAC key source (architecture §3: every motion-card command is authenticated):
from the file named by the parameter ``motion_card_key_file`` or the environment variable
``MCSS_MOTION_CARD_KEY`` (hex, at least 16 bytes). There is no default key and no unauthenticated
mode: a driver or emulator without a key refuses to start (``mcss bringup --fake`` makes a fresh random
key for each run; a lab keeps its key in a file on the rig computer, readable only by the account that
runs the drivers). Pure: no ROS import.
"""
from __future__ import annotations

from typing import Mapping

from mcss_core.params import ParameterError, ParamSpec

from ..protocol import MIN_KEY_BYTES

__all__ = ["MOTION_CARD_KEY_ENV", "MOTION_CARD_KEY_FILE", "motion_card_key"]

MOTION_CARD_KEY_ENV = "MCSS_MOTION_CARD_KEY"
MOTION_CARD_KEY_FILE = ParamSpec("motion_card_key_file", "string", "",
                                 f"file holding the motion cards' HMAC-SHA256 key as hex ('' = the environment "
                                 f"variable {MOTION_CARD_KEY_ENV}); required, there is no default key")


def motion_card_key(key_file: str, environ: Mapping[str, str]) -> bytes:
    """The motion cards' HMAC key from ``key_file`` (parameter motion_card_key_file) or, when that is
    empty, from ``environ[MCSS_MOTION_CARD_KEY]``; hex text, at least MIN_KEY_BYTES bytes. Exactly one
    source; :class:`DriverConfigError` (= ``ParameterError``) naming the source and the problem
    otherwise (never a default)."""
    env_text = environ.get(MOTION_CARD_KEY_ENV, "")
    if key_file and env_text:
        raise ParameterError(f"parameter motion_card_key_file: given while {MOTION_CARD_KEY_ENV} is also set; "
                             f"use one key source")
    if key_file:
        where = f"parameter motion_card_key_file ({key_file})"
        try:
            with open(key_file, "r", encoding="ascii") as fh:
                text = fh.read().strip()
        except (OSError, UnicodeDecodeError) as exc:
            raise ParameterError(f"{where}: cannot read the key: {getattr(exc, 'strerror', None) or exc}") from None
    elif env_text:
        where, text = f"environment variable {MOTION_CARD_KEY_ENV}", env_text.strip()
    else:
        raise ParameterError(f"motion card key: none given; set {MOTION_CARD_KEY_ENV} (hex, at least "
                             f"{2 * MIN_KEY_BYTES} hex digits) or the parameter motion_card_key_file. Every "
                             f"motion-card command is authenticated and there is no default key")
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise ParameterError(f"{where}: the key is not hex text") from None
    if len(key) < MIN_KEY_BYTES:
        raise ParameterError(f"{where}: the key has {len(key)} bytes, at least {MIN_KEY_BYTES} are needed")
    return key
