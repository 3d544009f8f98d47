# A local OpenAI-compatible server, e.g. vLLM serving Qwen2.5-VL:
#   vllm serve Qwen/Qwen2.5-VL-7B-Instruct --port 8000
# (Ollama: base_url http://localhost:11434/v1 and its model tag). No key is needed.
kind: openai
model: Qwen/Qwen2.5-VL-7B-Instruct
base_url: http://localhost:8000/v1
api_key_env: null
temperature: 0.0
max_tokens: 2048
seed: 0
timeout_s: 300  # a single local GPU answers slowly under load
max_retries: 2
backoff_s: 1.0
max_concurrency: 2
cache_dir: .state/vlm/cache/local
log_dir: .state/vlm/log/local
