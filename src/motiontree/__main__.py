from motiontree.cli import main

main()
