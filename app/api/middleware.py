"""ASGI middleware: a request body size limit, and the audit log of mutating requests and refusals."""

from __future__ import annotations

import json
import logging

from anyio import to_thread
from sqlalchemy.orm import Session, sessionmaker
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.api.problems import MEDIA_TYPE
from app.services import access

log = logging.getLogger(__name__)
MUTATING = {"POST", "PUT", "PATCH", "DELETE"}


class BodyLimit:
    """Answers 413 (problem+json) to a body over `max_bytes`, by Content-Length or as it streams in;
    smaller bodies are read whole and handed on."""

    def __init__(self, app: ASGIApp, max_bytes: int):
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = dict(scope["headers"]).get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.max_bytes:
            await self._too_large(scope, send)
            return
        chunks: list[bytes] = []
        size = 0
        more = True
        while more:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_bytes:
                await self._too_large(scope, send)
                return
            chunks.append(chunk)
            more = message.get("more_body", False)
        body = b"".join(chunks)
        sent = False

        async def replay() -> Message:
            nonlocal sent
            if sent:
                return await receive()
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}

        await self.app(scope, replay, send)

    async def _too_large(self, scope: Scope, send: Send) -> None:
        body = json.dumps(
            {
                "type": "about:blank",
                "title": "Payload too large",
                "status": 413,
                "detail": f"the request body is over the limit of {self.max_bytes} bytes",
                "instance": scope.get("path", ""),
            }
        ).encode()
        headers = [(b"content-type", MEDIA_TYPE.encode()), (b"content-length", str(len(body)).encode())]
        await send({"type": "http.response.start", "status": 413, "headers": headers})
        await send({"type": "http.response.body", "body": body})


class AuditLog:
    """Records every mutating request made with a valid key: the key, what and the status answered. One
    refused before that (no or unknown key, too many requests) only counts in its client address's row
    for that reason, so anyone who reaches the port can add a few rows, not one per request."""

    def __init__(self, app: ASGIApp, sessions: sessionmaker[Session]):
        self.app, self.sessions = app, sessions

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] not in MUTATING:
            await self.app(scope, receive, send)
            return
        status = 500

        async def watch(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
            await send(message)

        try:
            await self.app(scope, receive, watch)
        finally:
            actor = scope.get("state", {}).get("actor")
            method, path = scope["method"], scope["path"]
            if actor is None or status == 429:
                client = scope["client"][0] if scope.get("client") else "unknown"
                reason = _refusal(status, actor, b"x-api-key" in dict(scope["headers"]))
                await to_thread.run_sync(self._refused, client, reason, method, path, status)
            else:
                await to_thread.run_sync(self._write, actor, method, path, status)

    def _write(self, actor: tuple[int, str], method: str, path: str, status: int) -> None:
        try:
            with self.sessions.begin() as session:
                access.record(session, actor, method, path, status)
        except Exception:
            log.exception("could not write the audit log for %s %s", method, path)

    def _refused(self, client: str, reason: str, method: str, path: str, status: int) -> None:
        try:
            with self.sessions.begin() as session:
                access.record_refusal(session, client, reason, status, method, path)
        except Exception:
            log.exception("could not count the refusal of %s %s", method, path)


def _refusal(status: int, actor: tuple[int, str] | None, sent_key: bool) -> str:
    """Why a request without a key to answer for it (or over its key's rate) was refused."""
    if status == 429:
        return f"too many requests with key {actor[0]}" if actor else "too many requests"
    if status == 401:
        return "unknown or revoked API key" if sent_key else "no API key"
    return f"status {status} before any key was checked"
