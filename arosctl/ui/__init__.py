"""The interactive side: rich renderers for live tables, and the prompt-toolkit shell."""
