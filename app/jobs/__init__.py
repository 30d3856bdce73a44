"""Planning jobs behind one small interface (`JobQueue`), and the nightly scheduler."""
