"""Anthropic's messages API through the official ``anthropic`` SDK.

Images go as base64 ``image`` blocks before the text of the first user message. The 2.x SDK speaks
an API version without sampling parameters, so ``temperature`` and ``seed`` are not sent (they still
enter the cache digest, which describes the request the experiment asked for). The SDK's own retries
are off (``max_retries=0``): ``client.py`` retries, so the count is ours.
"""

from __future__ import annotations

import base64
from typing import Any

import anthropic

from collabot.vlm.providers.interface import VLMRequest, sdk_error


class AnthropicMessages:
    """A ``Provider`` speaking ``POST {base_url}/v1/messages``."""

    def __init__(self, api_key: str, base_url: str | None, timeout_s: float) -> None:
        self._client = anthropic.Anthropic(api_key=api_key, base_url=base_url, timeout=timeout_s, max_retries=0)

    @staticmethod
    def messages(request: VLMRequest) -> list[dict[str, Any]]:
        """The request's turns as messages, the images on the first user message."""
        messages: list[dict[str, Any]] = []
        for index, turn in enumerate(request.turns):
            if index == 0:
                images = [{"type": "image", "source": {"type": "base64", "media_type": "image/png",
                                                       "data": base64.b64encode(png).decode()}}
                          for png in request.images]
                messages.append({"role": "user", "content": [*images, {"type": "text", "text": turn.text}]})
            else:
                messages.append({"role": turn.role, "content": turn.text})
        return messages

    def complete(self, request: VLMRequest) -> str:
        try:
            response = self._client.messages.create(
                model=request.model, max_tokens=request.max_tokens, messages=self.messages(request),
                **({"system": request.system} if request.system else {}))
        except anthropic.AnthropicError as error:
            raise sdk_error("anthropic", error, anthropic.APIStatusError, anthropic.APIConnectionError) from None
        return "".join(block.text for block in response.content if block.type == "text")
