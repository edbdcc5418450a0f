from settlecheck.cli import main

main()
