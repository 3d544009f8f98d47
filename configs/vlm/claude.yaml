# Claude through Anthropic's messages API; the key is read from $ANTHROPIC_API_KEY.
# The SDK's API version takes no sampling parameters: temperature and seed are not sent.
kind: anthropic
model: claude-sonnet-4-5
api_key_env: ANTHROPIC_API_KEY
max_tokens: 2048
timeout_s: 120
max_retries: 4
backoff_s: 2.0
max_concurrency: 4
cache_dir: .state/vlm/cache/claude
log_dir: .state/vlm/log/claude
