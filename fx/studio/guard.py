"""The studio's front door: requests must name this machine in their Host header (a page on another
site that points its own name at 127.0.0.1, DNS rebinding, is refused) and, when a browser sends an
Origin, come from the studio's own page, the same host and port (another site's script, or another
local web app's, cannot drive it)."""

from urllib.parse import urlsplit

LOCAL_NAMES = ("127.0.0.1", "localhost", "::1")


def _host_name(value: str) -> str:
    """The name in a Host header or an origin's netloc, without its port ("[::1]:8765" -> "::1")."""
    value = value.strip().lower()
    if value.startswith("["):
        return value[1:].split("]", 1)[0]
    return value.rsplit(":", 1)[0] if value.count(":") == 1 else value


class HostGuard:
    """ASGI middleware: 403 for a foreign Host or Origin, on HTTP and WebSocket alike. names: the
    host names this server answers to (its bind address and the local names)."""

    def __init__(self, app, names):
        self.app = app
        self.names = {name.lower().strip("[]") for name in names} | set(LOCAL_NAMES)

    def refusal(self, headers: dict) -> str | None:
        """Why a request with these headers is refused, or None."""
        host = headers.get("host", "")
        if _host_name(host) not in self.names:
            return f"Host {host!r} is not this studio's; open it at its own address"
        origin = headers.get("origin")
        if origin is not None:  # the same origin: this host and this port (another local app's page is foreign)
            parts = urlsplit(origin)
            if parts.scheme not in ("http", "https") or parts.netloc.lower() != host.strip().lower():
                return f"Origin {origin!r} is not this studio's page"
        return None

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        headers = {key.decode("latin-1"): value.decode("latin-1") for key, value in scope["headers"]}
        reason = self.refusal(headers)
        if reason is None:
            return await self.app(scope, receive, send)
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": reason[:120]})
            return None
        body = f"fx studio: {reason}\n".encode()
        await send({"type": "http.response.start", "status": 403, "headers": [(b"content-type", b"text/plain")]})
        await send({"type": "http.response.body", "body": body})
        return None
