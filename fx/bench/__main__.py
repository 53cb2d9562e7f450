from fx.bench import main

raise SystemExit(main())
