"""rig_bag: record | play | info | recover (the same as `ros2 run rig_bag <verb>`)."""

import sys

from rig_core.boundary import user_boundary

USAGE = "usage: rig_bag {record,play,info,recover} ...   (rig_bag VERB --help for more)"


@user_boundary("rig_bag")
def main():
    verbs = {"record": "rig_bag.record", "play": "rig_bag.play", "info": "rig_bag.info",
             "recover": "rig_bag.recover"}
    if len(sys.argv) < 2 or sys.argv[1] not in verbs:
        print(USAGE, file=sys.stderr)
        return 0 if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help") else 2
    import importlib
    verb = sys.argv.pop(1)
    return importlib.import_module(verbs[verb]).main()


if __name__ == "__main__":
    sys.exit(main())
