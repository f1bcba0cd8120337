# The trade (scripts/trade.py) on a render farm: each of its scenes is a task of the step
# Scenes, and so is the shading-cost table ('shading'); the step Merge, once they are all done,
# joins their parts into trade.md, trade.json and trade.png.  The figures equal a single
# machine's `trade.py --out DIR` run's, apart from the timings (tests/blender/test_farm.py).
# Open Job Description (the job format AWS Deadline Cloud runs); see docs/farm.md.
#
#   openjd check farm/openjd/trade.yaml
#   openjd run farm/openjd/trade.yaml --step Merge --run-dependencies -p OutDir=out/trade
#   openjd run farm/openjd/trade.yaml --step Scenes -tp Scene=ROUGH:0.05 -p OutDir=out/trade \
#       -p Blender=python -p "Options=--width 320 --height 240"
#
# Each task runs  <Blender> <ProjectDir>/scripts/trade.py -- --scene NAME --out <OutDir>/parts/NAME <Options>
# and Merge       <Blender> <ProjectDir>/scripts/trade.py -- --merge <OutDir>/parts/* --out <OutDir>
# (Blender itself or a Python with the bpy module: trade.py reads its arguments after `--`).
# The scenes are the full run's (trade.py FULL_SCENES); Options may change sizes, samples,
# repeats, twins and dicing rates, not the scenes (--quick and --scenes pick other scenes: the
# tasks of scenes outside them fail, saying so).
specificationVersion: 'jobtemplate-2023-09'
name: Analytic Bump trade
description: Every method side by side on the trade's scenes, a scene per task, merged into one report.
parameterDefinitions:
- name: Blender
  type: STRING
  description: >-
    The command line that runs a Python script with Blender, the script's path to follow it:
    Blender itself (the default), or a Python that has the bpy module ('python', a venv's python).
    Split into words as a shell does (quote a path with spaces).  trade.png needs matplotlib in its Python.
  default: blender -b --python-exit-code 1 -P
  minLength: 1
- name: ProjectDir
  type: PATH
  objectType: DIRECTORY
  dataFlow: IN
  description: >-
    The Analytic Bump checkout (scripts/trade.py in it).  The default '.' is this template's
    folder (farm/openjd): the job then uses the checkout that holds it.
  default: .
- name: OutDir
  type: PATH
  objectType: DIRECTORY
  dataFlow: OUT
  description: Where trade.md, trade.json and trade.png are written, the scenes' parts in its parts/ folder.
- name: Options
  type: STRING
  description: More trade.py flags for every scene's task, e.g. '--width 320 --height 240 --repeat 1'.
  default: ''
steps:
- name: Scenes
  parameterSpace:
    taskParameterDefinitions:
    - name: Scene
      type: STRING
      range: ['WAVES:0.001', 'WAVES:0.01', 'WAVES:0.05', 'SCALES:0.001', 'SCALES:0.01', 'SCALES:0.05',
              'ROUGH:0.001', 'ROUGH:0.01', 'ROUGH:0.05', 'shading']
  script:
    actions:
      onRun:
        command: bash
        args: ['{{Task.File.Run}}', '{{Param.Blender}}', '{{Param.ProjectDir}}', '{{Param.OutDir}}',
               '{{Task.Param.Scene}}', '{{Param.Options}}']
    embeddedFiles:
    - name: Run
      type: TEXT
      filename: trade-scene.sh
      data: |
        # trade-scene.sh BLENDER PROJECT_DIR OUT_DIR SCENE OPTIONS
        # Values arrive as arguments, never pasted into this script's text.
        set -euo pipefail
        fail() { echo "trade.yaml: error: $*" >&2; exit 2; }
        blender_line="$1" project="$2" out_dir="$3" scene="$4" options="$5"
        eval "blender=($blender_line)" 2>/dev/null || fail "the job parameter Blender is not a command line: $blender_line"
        [ ${#blender[@]} -gt 0 ] || fail "the job parameter Blender is empty"
        command -v "${blender[0]}" >/dev/null 2>&1 \
            || fail "the job parameter Blender names '${blender[0]}', which this worker does not have (set Blender to its Blender, or to a Python with the bpy module)"
        # ProjectDir left at its default is this template's folder: the checkout is two up.
        if [ ! -f "$project/scripts/trade.py" ] && [ -f "$project/../../scripts/trade.py" ]; then
            project="$project/../.."
        fi
        [ -f "$project/scripts/trade.py" ] || fail "no scripts/trade.py in ProjectDir $project"
        eval "opts=($options)" 2>/dev/null || fail "the job parameter Options is not a list of flags: $options"
        "${blender[@]}" "$project/scripts/trade.py" -- --scene "$scene" --out "$out_dir/parts/${scene//:/_}" "${opts[@]}"
- name: Merge
  dependencies:
  - dependsOn: Scenes
  script:
    actions:
      onRun:
        command: bash
        args: ['{{Task.File.Run}}', '{{Param.Blender}}', '{{Param.ProjectDir}}', '{{Param.OutDir}}']
    embeddedFiles:
    - name: Run
      type: TEXT
      filename: trade-merge.sh
      data: |
        # trade-merge.sh BLENDER PROJECT_DIR OUT_DIR: every part in OUT_DIR/parts into OUT_DIR
        set -euo pipefail
        fail() { echo "trade.yaml: error: $*" >&2; exit 2; }
        blender_line="$1" project="$2" out_dir="$3"
        eval "blender=($blender_line)" 2>/dev/null || fail "the job parameter Blender is not a command line: $blender_line"
        [ ${#blender[@]} -gt 0 ] || fail "the job parameter Blender is empty"
        command -v "${blender[0]}" >/dev/null 2>&1 \
            || fail "the job parameter Blender names '${blender[0]}', which this worker does not have (set Blender to its Blender, or to a Python with the bpy module)"
        if [ ! -f "$project/scripts/trade.py" ] && [ -f "$project/../../scripts/trade.py" ]; then
            project="$project/../.."
        fi
        [ -f "$project/scripts/trade.py" ] || fail "no scripts/trade.py in ProjectDir $project"
        shopt -s nullglob
        parts=("$out_dir"/parts/*/)
        [ ${#parts[@]} -gt 0 ] || fail "no parts in $out_dir/parts: run the step Scenes first"
        "${blender[@]}" "$project/scripts/trade.py" -- --merge "${parts[@]}" --out "$out_dir"
