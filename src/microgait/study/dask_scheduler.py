"""Where a Dask scheduler is and how safely to reach it: its address, mutual TLS.

* :func:`parse_scheduler_address` turns ``host``, ``tcp://host:port`` or
  ``tls://host:port`` into the address Dask wants (port 8786 by default).
* :func:`check_scheduler_security` refuses plain TCP to another machine unless the user
  says ``--insecure``.
* :class:`TLSFiles` holds the PEM files of a ``tls://`` connection.

Nothing here imports Dask: the CLI checks a scheduler before Dask is imported or any
study file is written. :class:`~microgait.study.dask_executor.DaskExecutor` uses these.
"""

from __future__ import annotations

import ipaddress
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from microgait.errors import ConfigError

#: Schemes of a scheduler address.
SCHEMES = ("tcp", "tls")
#: Default port of a Dask scheduler.
DEFAULT_PORT = 8786

_ADDRESS = re.compile(
    r"^(?:(?P<scheme>[a-z]+)://)?(?P<host>\[[0-9a-fA-F:.]+\]|[^:/\[\]\s]+)(?::(?P<port>\d+))?$"
)


@dataclass(frozen=True)
class TLSFiles:
    """PEM files of a mutual-TLS connection to a scheduler (``distributed.Security``).

    Attributes:
        ca_file: the certificate authority that signed the scheduler's certificate.
        cert_file: this client's certificate.
        key_file: this client's private key.

    Raises:
        ConfigError: a file that does not exist, naming its CLI flag.
    """

    ca_file: Path
    cert_file: Path
    key_file: Path

    def __post_init__(self) -> None:
        for flag, path in (
            ("--tls-ca", self.ca_file),
            ("--tls-cert", self.cert_file),
            ("--tls-key", self.key_file),
        ):
            if not Path(path).is_file():
                raise ConfigError(flag, f"no such file: {path}")

    @classmethod
    def from_options(
        cls, ca_file: Path | None, cert_file: Path | None, key_file: Path | None
    ) -> TLSFiles | None:
        """The files of ``--tls-ca``, ``--tls-cert``, ``--tls-key``: all three, or None.

        Raises:
            ConfigError: some but not all given (naming a missing one), or a missing file.
        """
        given = {"--tls-ca": ca_file, "--tls-cert": cert_file, "--tls-key": key_file}
        named = [flag for flag, path in given.items() if path is not None]
        if not named:
            return None
        for flag, path in given.items():
            if path is None:
                raise ConfigError(flag, f"needed with {', '.join(named)}")
        return cls(Path(ca_file), Path(cert_file), Path(key_file))  # type: ignore[arg-type]

    def security(self) -> Any:
        """The ``distributed.Security`` of these files, encryption required."""
        from distributed import Security

        return Security(
            tls_ca_file=str(self.ca_file),
            tls_client_cert=str(self.cert_file),
            tls_client_key=str(self.key_file),
            require_encryption=True,
        )


def parse_scheduler_address(text: str) -> str:
    """A scheduler address as Dask wants it: ``tcp://host:port`` or ``tls://host:port``.

    ``host`` alone means ``tcp://host:8786``.

    Raises:
        ConfigError: naming ``--scheduler``.
    """
    match = _ADDRESS.match(text.strip())
    if match is None:
        raise ConfigError(
            "--scheduler", f"not a scheduler address (tcp://HOST:PORT or tls://HOST:PORT): {text!r}"
        )
    scheme = match["scheme"] or "tcp"
    if scheme not in SCHEMES:
        raise ConfigError("--scheduler", f"scheme must be tcp:// or tls://, got {scheme}://")
    port = int(match["port"]) if match["port"] else DEFAULT_PORT
    if not 0 < port < 65536:
        raise ConfigError("--scheduler", f"port must be in 1..65535, got {port}")
    return f"{scheme}://{match['host']}:{port}"


def is_loopback_address(address: str) -> bool:
    """Whether a parsed scheduler address (``scheme://host:port``) is on this machine."""
    host = address.split("://", 1)[-1].rsplit(":", 1)[0].strip("[]")
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:  # a host name: not resolved (that would need the network)
        return False


def check_scheduler_security(address: str, *, tls: bool, insecure: bool) -> None:
    """Refuse a plain ``tcp://`` scheduler on another machine unless ``insecure``.

    Over plain TCP the trial jobs and results cross the network unencrypted, and anyone
    who reaches the scheduler can submit code to its workers. With ``insecure`` the study
    runs anyway, after a warning on stderr.

    Raises:
        ConfigError: naming ``--scheduler``.
    """
    if tls or address.startswith("tls://") or is_loopback_address(address):
        return
    if not insecure:
        raise ConfigError(
            "--scheduler",
            f"{address} is plain TCP to another machine: jobs and results would travel "
            "unencrypted and unauthenticated; use tls://HOST:PORT with --tls-ca, --tls-cert "
            "and --tls-key, or pass --insecure on a network you trust",
        )
    sys.stderr.write(
        f"microgait: warning: --insecure: talking to {address} over unencrypted, "
        "unauthenticated TCP\n"
    )
