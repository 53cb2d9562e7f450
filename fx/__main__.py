from fx.cli import main

raise SystemExit(main())
