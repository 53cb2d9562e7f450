from fx.cli import run

run()
