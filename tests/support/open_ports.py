"""What a stranger reaches: every TCP port some processes listen on, probed
without the sweep's credentials.

``listening(pids)`` finds the ports (psutil); ``strangers_answer(ports)``
knocks on each as a client without credentials would, and says which
answered as a Dask server (a scheduler, a worker, a nanny):

- a plain Dask comm (``tcp://``) and the ``identity`` RPC;
- TLS with no client certificate, and TLS with a stranger's certificate
  (``Security.temporary()``: a key pair of its own), each then ``identity``;
  the probe does not check the server's certificate, so that only the
  server's refusal of the client can stop it.

``http`` finds the ports that answer an HTTP GET with a status line (a
dashboard, the health and metrics pages). With the right ``security`` the same
probe must answer (``answers``): the control that the probe can succeed. Every
port is knocked on at once, and a port that refuses is not knocked on again.
``write_credentials`` writes a certificate and its key (its own authority) for
a cluster a test starts.
"""

from __future__ import annotations

import asyncio
import functools
import ipaddress
import ssl

import psutil

TIMEOUT = 5.0       # a worker busy in a scene answered in about 1 s without TLS


def tree(pid: int) -> list[int]:
    """``pid`` and every process below it."""
    try:
        root = psutil.Process(pid)
        return [pid, *(c.pid for c in root.children(recursive=True))]
    except psutil.NoSuchProcess:
        return []


def listening(pids) -> dict[tuple[str, int], int]:
    """(address, port) -> pid of every TCP socket the processes ``pids`` listen on."""
    out = {}
    for pid in pids:
        try:
            for c in psutil.Process(pid).net_connections(kind="tcp"):
                if c.status == psutil.CONN_LISTEN:
                    out[(c.laddr.ip, c.laddr.port)] = pid
        except psutil.Error:
            pass
    return out


def reachable(ip: str) -> str:
    """The address to knock on for a socket bound to ``ip`` (a wildcard: the loopback)."""
    return {"0.0.0.0": "127.0.0.1", "::": "::1"}.get(ip, ip)


def url(scheme: str, ip: str, port: int) -> str:
    host = reachable(ip)
    return f"{scheme}://[{host}]:{port}" if ":" in host else f"{scheme}://{host}:{port}"


def on_loopback(ip: str) -> bool:
    return ipaddress.ip_address(ip).is_loopback


@functools.lru_cache(maxsize=2)
def stranger_context(certificate: bool) -> ssl.SSLContext:
    """A TLS client that takes any server, with a stranger's certificate or none
    (one of each per process: the stranger's key pair is made once)."""
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
    ctx.check_hostname = False
    ctx.verify_mode = ssl.CERT_NONE
    if certificate:
        import os
        import tempfile
        from distributed import Security
        stranger = Security.temporary()
        with tempfile.TemporaryDirectory() as tmp:
            cert, key = os.path.join(tmp, "cert.pem"), os.path.join(tmp, "key.pem")
            with open(cert, "w") as fh:
                fh.write(stranger.tls_client_cert)
            with open(key, "w") as fh:
                fh.write(stranger.tls_client_key)
            ctx.load_cert_chain(cert, key)
    return ctx


async def _identity(address: str, **connection_args) -> str | None:
    """The ``type`` a Dask server at ``address`` gives for ``identity``, or None
    when nothing answers (refused, closed, a failed handshake, a timeout).

    One attempt, as ``distributed.comm.connect`` makes each of its own (the
    connector, then Dask's handshake): its retries until its timeout would only
    knock again on a port that has just refused, and a server busy in a scene
    still takes the connection within ``TIMEOUT``."""
    from distributed.comm import registry
    from distributed.comm.addressing import parse_address
    scheme, loc = parse_address(address)
    connector = registry.get_backend(scheme).get_connector()
    try:
        comm = await asyncio.wait_for(connector.connect(loc, deserialize=True, **connection_args),
                                      TIMEOUT)
    except Exception:
        return None
    try:
        await asyncio.wait_for(comm.write(comm.handshake_info()), TIMEOUT)
        await asyncio.wait_for(comm.read(), TIMEOUT)
        await asyncio.wait_for(comm.write({"op": "identity", "reply": True}), TIMEOUT)
        reply = await asyncio.wait_for(comm.read(), TIMEOUT)
    except Exception:
        return None
    finally:
        comm.abort()
    if isinstance(reply, dict):
        return str(reply.get("type", reply))[:60]
    return repr(reply)[:60]


async def _knock(ip: str, port: int) -> list[str]:
    ways = [("tcp", url("tcp", ip, port), {}),
            ("tls without a certificate", url("tls", ip, port),
             {"ssl_context": stranger_context(False)}),
            ("tls with a stranger's certificate", url("tls", ip, port),
             {"ssl_context": stranger_context(True)})]
    found = await asyncio.gather(*(_identity(address, **args) for _, address, args in ways))
    return [f"{ip}:{port} answered {what} over {how}"
            for (how, _, _), what in zip(ways, found) if what is not None]


def strangers_answer(ports) -> list[str]:
    """What answered, port by port, a client without the sweep's credentials
    (``ports``: (address, port) pairs); empty when nothing did."""
    async def all_of():
        return await asyncio.gather(*(_knock(ip, port) for ip, port in ports))
    return [line for lines in asyncio.run(all_of()) for line in lines]


def answers(ports, security) -> dict[tuple[str, int], str | None]:
    """(address, port) -> the ``identity`` a TLS client with ``security`` (the
    right credentials) gets there, or None; every port at once."""
    args = security.get_connection_args("client")

    async def all_of():
        return await asyncio.gather(*(_identity(url("tls", ip, port), **args)
                                      for ip, port in ports))
    return dict(zip(ports, asyncio.run(all_of())))


async def _status_line(ip: str, port: int) -> str | None:
    try:
        reader, writer = await asyncio.wait_for(asyncio.open_connection(reachable(ip), port),
                                                TIMEOUT)
    except Exception:
        return None
    try:
        writer.write(b"GET /health HTTP/1.0\r\nHost: x\r\n\r\n")
        await asyncio.wait_for(writer.drain(), TIMEOUT)
        line = (await asyncio.wait_for(reader.readline(), TIMEOUT)).decode(errors="replace")
    except Exception:
        return None
    finally:
        writer.close()
    line = line.strip()
    return line if line.startswith("HTTP/") else None


def http(ports) -> list[tuple[str, int]]:
    """The ports that answer ``GET /health`` with an HTTP status line (a dashboard,
    the health and metrics pages); every port at once."""
    async def all_of():
        return await asyncio.gather(*(_status_line(ip, port) for ip, port in ports))
    return [p for p, line in zip(ports, asyncio.run(all_of())) if line is not None]


def write_credentials(folder) -> tuple[str, str]:
    """A new self-signed certificate (its own authority) and its key, written
    to ``folder/cert.pem`` and ``folder/key.pem``: their paths."""
    import os
    from distributed import Security
    made = Security.temporary()
    paths = []
    for name, text in (("cert.pem", made.tls_scheduler_cert), ("key.pem", made.tls_scheduler_key)):
        path = os.path.join(str(folder), name)
        with open(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600), "w") as fh:
            fh.write(text)
        paths.append(path)
    return paths[0], paths[1]


def files_security(cert: str, key: str):
    """The client's ``Security`` of a certificate file that is its own authority."""
    from distributed import Security
    return Security(require_encryption=True, tls_ca_file=cert, tls_client_cert=cert,
                    tls_client_key=key)
