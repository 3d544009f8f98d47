"""Result tables: CSV rows and markdown summaries, written atomically."""

from collabot.report.episodes import success_table, write_episode_report

__all__ = ["success_table", "write_episode_report"]
