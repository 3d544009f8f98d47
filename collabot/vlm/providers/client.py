"""The one place that makes provider calls robust: cache, concurrency limit, retries, logs.

Every adapter is wrapped in a ``ProviderClient``. A call first looks up the response cache (a hit
costs nothing and makes no request); otherwise it takes a slot of the endpoint's semaphore (shared
by every client of the same kind and base URL, so threads together stay under ``max_concurrency``),
and retries rate limits, server errors, timeouts and lost connections with exponential backoff.
Each attempt is written to the exchange log. The key is read from the environment variable the
config names, handed to the SDK and to nothing else; every reply and error text this module
returns, writes or raises goes through ``redaction.redact`` first, which also removes pieces and
masked echoes of the key that a provider's error message may hold. Only replies enter the response
cache: a failed call stores nothing there, so the next run asks again.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Callable, Sequence

from collabot.errors import ConfigError
from collabot.vlm.providers.config import ProviderConfig
from collabot.vlm.providers.digest import record_digest, request_record
from collabot.vlm.providers.exchange_log import Exchange, ExchangeLog, utc_now
from collabot.vlm.providers.interface import Provider, ProviderError, Turn, VLMRequest
from collabot.vlm.providers.redaction import redact
from collabot.vlm.providers.response_store import ResponseStore

log = logging.getLogger(__name__)

_SLOTS: dict[tuple[str, str], tuple[int, threading.BoundedSemaphore]] = {}
_SLOTS_LOCK = threading.Lock()
NO_KEY = "not-needed"  # what an SDK is given for an endpoint configured with api_key_env: null


def endpoint_slots(kind: str, base_url: str | None, limit: int) -> threading.BoundedSemaphore:
    """The semaphore of one endpoint (kind + base URL), created with ``limit`` slots by its first user.

    Clients built later for the same endpoint share it, so a process never has more than that many
    calls in flight there, however many clients or threads it has.
    """
    key = (kind, base_url or "")
    with _SLOTS_LOCK:
        if key not in _SLOTS:
            _SLOTS[key] = (limit, threading.BoundedSemaphore(limit))
        first_limit, slots = _SLOTS[key]
    if first_limit != limit:
        log.warning("%s at %s already limited to %d concurrent calls; max_concurrency %d ignored",
                    kind, base_url or "its default endpoint", first_limit, limit)
    return slots


class ProviderClient:
    """A provider with the config's cache, concurrency limit, retries and exchange log around it.

    Args:
        config: the provider's settings.
        provider: the adapter that makes one call (``OpenAIChat``, ``GeminiGenerate``, ...).
        secret: the key the adapter was given, redacted from everything returned, written or raised.
        sleep: how backoff waits (tests pass a recorder).
    """

    def __init__(self, config: ProviderConfig, provider: Provider, *, secret: str | None = None,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.config = config
        self.provider = provider
        self._secret = secret
        self._sleep = sleep
        self.cache = ResponseStore(config.cache_dir) if config.cache_dir and config.kind != "replay" else None
        self.log = ExchangeLog(config.log_dir) if config.log_dir else None
        self._slots = endpoint_slots(config.kind, config.base_url, config.max_concurrency)

    def new_request(self, turns: Sequence[Turn], images: Sequence[bytes] = (), system: str = "") -> VLMRequest:
        """A request for this client's model with the config's sampling parameters."""
        return VLMRequest(model=self.config.model, turns=tuple(turns), images=tuple(images), system=system,
                          temperature=self.config.temperature, max_tokens=self.config.max_tokens,
                          seed=self.config.seed)

    def backoff_s(self, retry: int) -> float:
        """The wait before retry number ``retry`` (0-based): ``backoff_s`` doubled each time, capped."""
        return min(self.config.max_backoff_s, self.config.backoff_s * 2.0 ** retry)

    def complete(self, request: VLMRequest) -> str:
        """The reply to ``request`` (whole, redacted): from the cache (where it is kept capped), or from the
        provider after up to ``max_retries`` retries.

        Raises:
            ProviderError: a failure that is not retryable, or the last failure once retries run out.
        """
        record = request_record(self.config.digest_kind, request)
        digest = record_digest(record)
        if self.cache is not None and (text := self.cache.get(digest)) is not None:
            self._write(Exchange(digest, record, attempt=0, started_utc=utc_now(), duration_s=0.0,
                                 response_file=str(self.cache.path(digest)), cached=True))
            log.debug("%s %s: cache hit %s", self.config.kind, request.model, digest[:12])
            return text
        attempts, attempt = 1 + self.config.max_retries, 0
        while True:
            attempt += 1
            started, clock = utc_now(), time.perf_counter()
            try:
                with self._slots:
                    text = self._redact(self.provider.complete(request))
            except ProviderError as error:
                message = self._redact(str(error))
                self._write(Exchange(digest, record, attempt, started, time.perf_counter() - clock, error=message,
                                     status=error.status))
                if not error.retryable or attempt == attempts:
                    raise ProviderError(message if attempt == 1 else f"{message} (after {attempt} attempts)",
                                        retryable=error.retryable, status=error.status) from None
                wait = self.backoff_s(attempt - 1)
                log.warning("%s %s: attempt %d of %d failed (%s); retrying in %.2f s", self.config.kind,
                            request.model, attempt, attempts, message, wait)
                self._sleep(wait)
                continue
            duration = time.perf_counter() - clock
            stored = None if self.cache is None else str(self.cache.put(digest, record, text))
            self._write(Exchange(digest, record, attempt, started, duration, response=None if stored else text,
                                 response_chars=len(text), response_file=stored))
            return text

    def _redact(self, text: str) -> str:
        return redact(text, self._secret)

    def _write(self, exchange: Exchange) -> None:
        if self.log is not None:
            self.log.write(exchange)


def api_key(config: ProviderConfig) -> str | None:
    """The key from the environment variable ``config.api_key_env`` (None when the config needs none).

    Raises:
        ConfigError: the variable is named but not set.
    """
    if config.kind == "replay" or config.api_key_env is None:
        return None
    value = os.environ.get(config.api_key_env, "")
    if not value:
        raise ConfigError(f"environment variable {config.api_key_env} is not set (the {config.kind} key)",
                          field="api_key_env")
    return value


def provider_from_config(config: ProviderConfig, *, sleep: Callable[[float], None] = time.sleep) -> ProviderClient:
    """The ``ProviderClient`` a config describes; the SDK of its kind is imported only here.

    Raises:
        ConfigError: the key's environment variable is not set.
    """
    key = api_key(config)
    provider: Provider
    if config.kind == "openai":
        from collabot.vlm.providers.openai_chat import OpenAIChat

        provider = OpenAIChat(key or NO_KEY, config.base_url, config.timeout_s)
    elif config.kind == "gemini":
        from collabot.vlm.providers.gemini_generate import GeminiGenerate

        provider = GeminiGenerate(key or NO_KEY, config.base_url, config.timeout_s)
    elif config.kind == "anthropic":
        from collabot.vlm.providers.anthropic_messages import AnthropicMessages

        provider = AnthropicMessages(key or NO_KEY, config.base_url, config.timeout_s)
    else:
        from collabot.vlm.providers.replay import Replay

        provider = Replay(ResponseStore(config.cache_dir or ""), config.digest_kind)
    return ProviderClient(config, provider, secret=key, sleep=sleep)
