"""The EventSub test peer speaks Twitch's protocol: the third-party ``twitchAPI`` package
(its OAuth ``CodeFlow``, its Helix client and its ``EventSubWebsocket``, pointed at the
peer by their custom base URLs and connection URL) gets a token by the device code flow,
subscribes, and receives typed events, duplicates dropped, across a ``session_reconnect``,
with the revocation handler called."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest
from fixtures.eventsub_peer import CLIENT_ID, EventSubPeer, running_peer
from twitchAPI.eventsub.websocket import EventSubWebsocket
from twitchAPI.helper import first
from twitchAPI.oauth import CodeFlow
from twitchAPI.twitch import Twitch
from twitchAPI.type import AuthScope

SCOPES = [AuthScope.CHANNEL_READ_REDEMPTIONS, AuthScope.BITS_READ,
          AuthScope.MODERATOR_READ_FOLLOWERS, AuthScope.CHANNEL_READ_SUBSCRIPTIONS,
          AuthScope.CHANNEL_READ_HYPE_TRAIN]


@pytest.fixture
def peer() -> Iterator[EventSubPeer]:
    with running_peer(keepalive=10, keepalive_every=1.0) as peer:
        yield peer


async def _twitch(peer: EventSubPeer) -> Any:
    return await Twitch(CLIENT_ID, authenticate_app=False, base_url=peer.api,
                        auth_base_url=peer.auth)


def _wait(what: Any, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not what():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


async def test_twitchapi_gets_a_token_by_the_device_code_flow(peer: EventSubPeer) -> None:
    twitch = await _twitch(peer)
    flow = CodeFlow(twitch, SCOPES, auth_base_url=peer.auth)
    code, url = await flow.get_code()
    assert code and url.startswith("https://www.twitch.tv/activate")
    # Not approved yet: the client keeps polling (authorization_pending).
    waiting = asyncio.ensure_future(flow.wait_for_auth_complete())
    await asyncio.sleep(1.5)
    assert not waiting.done()
    peer.approve()
    token, refresh = await asyncio.wait_for(waiting, 10)
    assert token in peer.tokens and refresh in peer.refresh_tokens
    await twitch.set_user_authentication(token, SCOPES, refresh)  # GET /oauth2/validate
    user = await first(twitch.get_users(logins=["streamer"]))
    assert user is not None
    assert (user.id, user.login, user.display_name) == ("1337", "streamer", "Streamer")
    assert ("GET", "/oauth2/validate") in peer.requests
    await twitch.close()


async def test_twitchapi_eventsub_receives_every_kind_across_a_reconnect(
        peer: EventSubPeer) -> None:
    token, refresh = peer.grant()
    twitch = await _twitch(peer)
    await twitch.set_user_authentication(token, SCOPES, refresh)
    got: list[tuple[str, Any]] = []
    revoked: list[dict[str, Any]] = []
    lock = threading.Lock()

    def keep(kind: str) -> Any:
        async def callback(data: Any) -> None:
            with lock:
                got.append((kind, data))
        return callback

    async def on_revoke(payload: dict[str, Any]) -> None:
        revoked.append(payload)

    eventsub = EventSubWebsocket(twitch, connection_url=peer.ws_url,
                                 subscription_url=peer.api, revocation_handler=on_revoke)
    eventsub.start()  # blocks until the peer's session_welcome
    try:
        b = "1337"
        await eventsub.listen_channel_points_custom_reward_redemption_add(b, keep("redeem"))
        await eventsub.listen_channel_cheer(b, keep("cheer"))
        await eventsub.listen_channel_follow_v2(b, b, keep("follow"))
        await eventsub.listen_channel_subscribe(b, keep("sub"))
        await eventsub.listen_channel_subscription_gift(b, keep("gift"))
        await eventsub.listen_channel_subscription_message(b, keep("resub"))
        await eventsub.listen_channel_raid(keep("raid"), to_broadcaster_user_id=b)
        await eventsub.listen_hype_train_begin(b, keep("hype"))
        await eventsub.listen_hype_train_end(b, keep("hype_end"))
        assert len(peer.subscriptions) == 9

        peer.notify("channel.channel_points_custom_reward_redemption.add", duplicate=True)
        _wait(lambda: got)
        await asyncio.sleep(0.3)
        assert [k for k, _ in got] == ["redeem"]  # the duplicate was dropped by the client
        event = got[0][1].event
        assert event.reward.title == "Hug me" and event.reward.id == "rew-hug"
        assert event.user_name == "Viewer" and event.broadcaster_user_id == "1337"

        for kind in ("channel.cheer", "channel.follow", "channel.subscribe",
                     "channel.subscription.gift", "channel.subscription.message",
                     "channel.raid", "channel.hype_train.begin", "channel.hype_train.end"):
            assert peer.notify(kind) == 1
        _wait(lambda: len(got) == 9)
        by_kind = {k: d.event for k, d in got}
        assert by_kind["cheer"].bits == 100
        assert by_kind["gift"].total == 5
        assert by_kind["resub"].message.text == "two years already!"
        assert by_kind["resub"].cumulative_months == 24
        assert by_kind["raid"].from_broadcaster_user_name == "Raider"
        assert by_kind["raid"].viewers == 120
        assert by_kind["hype"].level == 2

        # session_reconnect: the client moves to the reconnect_url; the peer sees the old
        # socket closed by the client (not by its own 4004) and events keep coming.
        sessions = set(peer.sessions)
        peer.reconnect()
        _wait(lambda: all(s.old is None for s in peer.sessions.values())
              and len(peer.sent) > 0 and peer.sent[-1]["metadata"]["message_type"]
              in ("session_welcome", "session_keepalive"))
        await asyncio.sleep(0.5)
        assert set(peer.sessions) == sessions and 4004 not in peer.closes
        peer.notify("channel.follow")
        _wait(lambda: len(got) == 10)
        assert got[-1][0] == "follow"

        peer.revoke("channel.cheer")
        _wait(lambda: revoked)
        assert revoked[0]["subscription"]["status"] == "authorization_revoked"
        assert 4001 not in peer.closes  # the client never sent on the socket
    finally:
        await eventsub.stop()
        await twitch.close()


async def test_twitchapi_sees_the_documented_errors(peer: EventSubPeer) -> None:
    token, refresh = peer.grant(scopes=("bits:read",))
    twitch = await _twitch(peer)
    await twitch.set_user_authentication(token, [AuthScope.BITS_READ], refresh)
    eventsub = EventSubWebsocket(twitch, connection_url=peer.ws_url, subscription_url=peer.api)
    eventsub.start()
    try:
        from twitchAPI.type import (
            EventSubSubscriptionError,
            TwitchBackendException,
        )

        async def nothing(data: Any) -> None:
            return None

        with pytest.raises(EventSubSubscriptionError):  # 403: the scope is missing
            await eventsub.listen_channel_subscribe("1337", nothing)
        peer.helix_failures = 1
        with pytest.raises(TwitchBackendException):  # 500
            await eventsub.listen_channel_cheer("1337", nothing)
        await eventsub.listen_channel_cheer("1337", nothing)
    finally:
        await eventsub.stop()
        await twitch.close()
