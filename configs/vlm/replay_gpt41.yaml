# Replays the replies recorded by configs/vlm/gpt41.yaml (its cache folder), with no network and
# no key. Model and sampling parameters must match the recording run, or the digests do not match.
kind: replay
replay_of: openai
model: gpt-4.1
temperature: 0.0
max_tokens: 2048
seed: 0
cache_dir: .state/vlm/cache/gpt41
log_dir: .state/vlm/log/replay_gpt41
