"""OpenAI chat completions through the official ``openai`` SDK, for OpenAI and any compatible server.

``base_url`` points the same code at vLLM, Ollama or another server speaking the chat completions
API (e.g. ``http://localhost:8000/v1``). Images go as base64 PNG data URLs in ``image_url`` parts.
The SDK's own retries are off (``max_retries=0``): ``client.py`` retries, so the count is ours.
"""

from __future__ import annotations

import base64
from typing import Any

import openai

from collabot.vlm.providers.interface import VLMRequest, sdk_error


class OpenAIChat:
    """A ``Provider`` speaking ``POST {base_url}/chat/completions``."""

    def __init__(self, api_key: str, base_url: str | None, timeout_s: float) -> None:
        self._client = openai.OpenAI(api_key=api_key, base_url=base_url, timeout=timeout_s, max_retries=0)

    @staticmethod
    def messages(request: VLMRequest) -> list[dict[str, Any]]:
        """The request as chat messages: system first, the images on the first user message."""
        messages: list[dict[str, Any]] = [{"role": "system", "content": request.system}] if request.system else []
        for index, turn in enumerate(request.turns):
            if index == 0:
                images = [{"type": "image_url",
                           "image_url": {"url": "data:image/png;base64," + base64.b64encode(png).decode()}}
                          for png in request.images]
                messages.append({"role": "user", "content": [*images, {"type": "text", "text": turn.text}]})
            else:
                messages.append({"role": turn.role, "content": turn.text})
        return messages

    def complete(self, request: VLMRequest) -> str:
        try:
            response = self._client.chat.completions.create(
                model=request.model, messages=self.messages(request), temperature=request.temperature,
                max_tokens=request.max_tokens, **({"seed": request.seed} if request.seed is not None else {}))
        except openai.OpenAIError as error:
            raise sdk_error("openai", error, openai.APIStatusError, openai.APIConnectionError) from None
        if not response.choices:
            return ""
        return response.choices[0].message.content or ""
