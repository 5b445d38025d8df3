"""A test peer for the YouTube Data API v3 endpoints a chat reader uses (the tests' YouTube,
and the one ``kansei bench chat`` floods: a bench may start a test peer), built from the
public reference (developers.google.com/youtube/v3/docs and /live/docs): the JSON shapes of
``channels.list``, ``search.list``, ``videos.list`` (``liveStreamingDetails``) and
``liveChatMessages.list``, and Google's error body (``{"error": {"code", "message",
"errors": [{"reason", "domain", "message"}]}}``).

An HTTP server on 127.0.0.1, port 0, in a thread. The chat is a list of message resources;
the page token is the index of the next one. Faults for the next chat polls are queued with
:meth:`YouTubePeer.fault`: ``("status", 500)``, ``("timeout", seconds)``, ``("interval",
ms)``, ``("duplicate",)`` (the last page again, token unchanged), ``("malformed",)``,
``("huge", bytes)``, ``("error", status, reason)``. :attr:`YouTubePeer.script` instead
answers the polls from a recorded session, one ``{"status", "body"}`` a poll.
"""

from __future__ import annotations

import json
import threading
import time
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import parse_qs, urlsplit

__all__ = ["KEY", "YouTubePeer", "message", "running_peer"]

KEY = "test-key-0123456789"


def message(msg_id: str, text: str = "hello", *, author: str = "UCviewer",
            name: str = "Viewer", kind: str = "textMessageEvent", owner: bool = False,
            moderator: bool = False, member: bool = False,
            details: dict[str, Any] | None = None, chat_id: str = "chat1") -> dict[str, Any]:
    """A ``youtube#liveChatMessage`` resource (snippet + authorDetails)."""
    snippet: dict[str, Any] = {
        "type": kind, "liveChatId": chat_id, "authorChannelId": author,
        "publishedAt": "2026-12-23T21:00:00.000Z", "hasDisplayContent": True,
        "displayMessage": text}
    if kind == "textMessageEvent":
        snippet["textMessageDetails"] = {"messageText": text}
    field = {"superChatEvent": "superChatDetails", "superStickerEvent": "superStickerDetails",
             "newSponsorEvent": "newSponsorDetails",
             "memberMilestoneChatEvent": "memberMilestoneChatDetails",
             "membershipGiftingEvent": "membershipGiftingDetails",
             "messageDeletedEvent": "messageDeletedDetails",
             "userBannedEvent": "userBannedDetails"}.get(kind)
    if field is not None:
        snippet[field] = details or {}
    return {"kind": "youtube#liveChatMessage", "etag": f"e{msg_id}", "id": msg_id,
            "snippet": snippet,
            "authorDetails": {"channelId": author, "channelUrl": f"http://www.youtube.com/channel/{author}",
                              "displayName": name, "profileImageUrl": "", "isVerified": False,
                              "isChatOwner": owner, "isChatSponsor": member,
                              "isChatModerator": moderator}}


def _error(status: int, reason: str, text: str = "") -> dict[str, Any]:
    text = text or reason
    return {"error": {"code": status, "message": text,
                      "errors": [{"message": text, "domain": "youtube.liveChat",
                                  "reason": reason}]}}


class YouTubePeer:
    def __init__(self) -> None:
        self.key = KEY
        self.channels: dict[str, str] = {"@streamer": "UCstreamer"}
        self.live: dict[str, str] = {"UCstreamer": "video1"}
        self.videos: dict[str, dict[str, Any]] = {
            "video1": {"actualStartTime": "2026-12-23T20:00:00Z", "activeLiveChatId": "chat1",
                       "concurrentViewers": "12"}}
        self.chat: list[dict[str, Any]] = []
        self.interval_ms = 2000
        self.offline_at: str | None = None
        self.faults: deque[tuple[Any, ...]] = deque()
        self.script: deque[dict[str, Any]] | None = None
        self.requests: list[tuple[str, dict[str, str]]] = []
        self._last_start = 0
        self._lock = threading.Lock()
        self.server = ThreadingHTTPServer(("127.0.0.1", 0), self._handler())
        self.server.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/"

    def fault(self, *fault: Any) -> None:
        self.faults.append(fault)

    def polls(self) -> int:
        return sum(1 for path, _ in self.requests if path.endswith("liveChat/messages"))

    # -- the API --------------------------------------------------------------------------
    def answer(self, path: str, query: dict[str, str]) -> tuple[int, Any, float]:
        """(status, body (JSON-able, or bytes as they are), seconds to stall first)."""
        with self._lock:
            self.requests.append((path, query))
        if query.get("key") != self.key:
            return 400, _error(400, "badRequest", "API key not valid. Please pass a valid "
                                                 "API key."), 0.0
        route = path.strip("/")
        if route == "youtube/v3/channels":
            handle = query.get("forHandle", "")
            items = [{"kind": "youtube#channel", "etag": "c", "id": self.channels[handle]}] \
                if handle in self.channels else []
            return 200, {"kind": "youtube#channelListResponse", "etag": "c",
                         "pageInfo": {"totalResults": len(items), "resultsPerPage": 5},
                         "items": items}, 0.0
        if route == "youtube/v3/search":
            video = self.live.get(query.get("channelId", ""))
            found: list[dict[str, Any]] = [
                {"kind": "youtube#searchResult", "etag": "s",
                 "id": {"kind": "youtube#video", "videoId": video}}] if video else []
            return 200, {"kind": "youtube#searchListResponse", "etag": "s",
                         "regionCode": "US", "pageInfo": {"totalResults": len(found),
                                                          "resultsPerPage": 1},
                         "items": found}, 0.0
        if route == "youtube/v3/videos":
            videos: list[dict[str, Any]] = [
                {"kind": "youtube#video", "etag": "v", "id": vid,
                 "liveStreamingDetails": self.videos[vid]}
                for vid in query.get("id", "").split(",") if vid in self.videos]
            return 200, {"kind": "youtube#videoListResponse", "etag": "v",
                         "pageInfo": {"totalResults": len(videos),
                                      "resultsPerPage": len(videos)},
                         "items": videos}, 0.0
        if route == "youtube/v3/liveChat/messages":
            return self._messages(query)
        return 404, _error(404, "notFound", f"no such method {path}"), 0.0

    def _messages(self, query: dict[str, str]) -> tuple[int, Any, float]:
        if self.script is not None:
            if not self.script:
                return 403, _error(403, "liveChatEnded", "The live chat is no longer live."), 0.0
            step = self.script.popleft()
            return int(step["status"]), step["body"], 0.0
        chat_id = query.get("liveChatId", "")
        if chat_id not in {v.get("activeLiveChatId") for v in self.videos.values()}:
            return 404, _error(404, "liveChatNotFound", "The live chat that you are trying "
                                                        "to retrieve cannot be found."), 0.0
        fault = self.faults.popleft() if self.faults else ("none",)
        stall = 0.0
        interval = self.interval_ms
        if fault[0] == "status":
            return fault[1], _error(fault[1], "backendError", "Backend Error"), 0.0
        if fault[0] == "error":
            return fault[1], _error(fault[1], fault[2]), 0.0
        if fault[0] == "timeout":
            stall = float(fault[1])
        if fault[0] == "malformed":
            return 200, b'{"kind": "youtube#liveChatMessageListResponse", "items": [', 0.0
        if fault[0] == "huge":
            return 200, b'{"items": [' + b" " * int(fault[1]) + b"]}", 0.0
        if fault[0] == "interval":
            interval = int(fault[1])
        try:
            start = int(query.get("pageToken") or 0)
        except ValueError:
            return 400, _error(400, "pageTokenInvalid"), 0.0
        if fault[0] == "duplicate":
            start = self._last_start
        size = max(1, min(2000, int(query.get("maxResults") or 500)))
        items = self.chat[start:start + size]
        self._last_start = start
        body: dict[str, Any] = {
            "kind": "youtube#liveChatMessageListResponse", "etag": f"p{start}",
            "pollingIntervalMillis": interval,
            "pageInfo": {"totalResults": len(items), "resultsPerPage": size},
            "nextPageToken": str(start + len(items)) if fault[0] != "duplicate"
            else query.get("pageToken", "0") or "0",
            "items": items}
        if self.offline_at:
            body["offlineAt"] = self.offline_at
        return 200, body, stall

    # -- HTTP -------------------------------------------------------------------------------
    def _handler(self) -> type[BaseHTTPRequestHandler]:
        peer = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, format: str, *args: Any) -> None:
                pass

            def do_GET(self) -> None:
                parts = urlsplit(self.path)
                query = {k: v[-1] for k, v in parse_qs(parts.query).items()}
                status, body, stall = peer.answer(parts.path, query)
                if stall:
                    time.sleep(stall)
                data = body if isinstance(body, bytes) else json.dumps(body).encode()
                self.send_response(status)
                self.send_header("Content-Type", "application/json; charset=UTF-8")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                with suppress(OSError):
                    self.wfile.write(data)

        return Handler

    def start(self) -> None:
        threading.Thread(target=self.server.serve_forever, daemon=True,
                         name="youtube peer").start()

    def stop(self) -> None:
        self.server.shutdown()
        self.server.server_close()


@contextmanager
def running_peer() -> Iterator[YouTubePeer]:
    peer = YouTubePeer()
    peer.start()
    try:
        yield peer
    finally:
        peer.stop()
