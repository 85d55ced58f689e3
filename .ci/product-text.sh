#!/usr/bin/env bash
# The product speaks of itself: README, docs, comments, CLI text and reports describe the
# product and cite sources by author (docs/references.md). This check fails, printing
# file:line, on text that names a paper by a file name or speaks of how the work is
# organised (issues, reviews, spikes, work sessions, helpers) or of paths outside the
# repository.
#
#   .ci/product-text.sh            scan the repository (tracked and untracked, not ignored)
#
# Scanned: every *.rs, *.md, *.toml, *.py and *.sh, and the scripts in .ci/, except
# target/, fuzz corpora and artifacts, vendored third-party trees and this script.
# Needs bash, GNU grep, and git (or find outside a git checkout).
set -euo pipefail
cd "$(dirname "$0")/.."

list_files() {
    if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
        git ls-files -z -co --exclude-standard -- '*.rs' '*.md' '*.toml' '*.py' '*.sh' '.ci/*'
    else
        find . \( -name target -o -name .git \) -prune -o -type f \
            \( -name '*.rs' -o -name '*.md' -o -name '*.toml' -o -name '*.py' -o -name '*.sh' \
            -o -path './.ci/*' \) -print0
    fi
}

files=()
while IFS= read -r -d '' f; do
    f=${f#./}
    case "$f" in
        target/* | */target/* | fuzz/corpus/* | fuzz/artifacts/* | */vendor/* | vendor/* \
            | */third_party/* | third_party/* | .ci/product-text.sh) continue ;;
    esac
    [ -f "$f" ] && files+=("$f")
done < <(list_files)

hits=0
# report RULE: reads grep's `file:line:text` lines and prints each as `file:line: [RULE] text`.
report() {
    local rule=$1 file number text
    while IFS=: read -r file number text; do
        printf '%s:%s: [%s] %s\n' "$file" "$number" "$rule" "$text"
        hits=$((hits + 1))
    done
}
# scan PATTERN [GREP FLAGS]: `file:line:text` of every line matching PATTERN (grep -E).
scan() {
    local pattern=$1
    shift
    grep -HnE "$@" -e "$pattern" -- "${files[@]}" || true
}
# scan_match PATTERN [GREP FLAGS]: `file:line:match`, one per match.
scan_match() {
    local pattern=$1
    shift
    grep -HnoE "$@" -e "$pattern" -- "${files[@]}" || true
}

# A paper named by its file name instead of its authors.
report "paper cited by file name" < <(
    scan 'seeds? ?-?0[0-9]{2}\b' -i
    scan '\b[0-9]{3}_[0-9a-f]{16}(\.txt)?\b'
)

# "issue" as a unit of work. The verb stays: a CA issues certificates, the UI issues
# commands, every command the operator issues is logged. A match is the verb when a verb's
# object follows it, when "issues is" reads as a relative clause, or when its subject is
# one of the product's actors.
issue_verb='issue[sd]? (commands?|identit(y|ies)|certificates?|requests?|a|an|the|it|its|them|one|more|every|this|that)$'
issue_verb+='|issues (is|was)$'
issue_verb+='|\b(UI|CA|console|operator|backend|device|autopilot|user|widget|key) issues( [a-z]+)?$'
issue_verb+='|\b(widgets|keys|buttons|devices|consoles|operators) issue( [a-z]+)?$'
report "issue (work item)" < <(
    {
        scan_match '\bissue ?#?[0-9]+' -i
        scan_match '\b(the|this|that|an|later|next|earlier|future|previous|same)( [a-z0-9-]+){0,2} issues?( [a-z]+)?\b' -i
        scan_match '\b[a-z0-9]+-[a-z0-9-]+ issues?( [a-z]+)?\b' -i
        scan_match '\(issues?[:)]|\bissues?\)' -i
    } | grep -viE ":[^:]*(${issue_verb})" || true
)

# Code review and reviewers.
report "review (work process)" < <(scan '\b(code )?review(er|ed)?\b' -i)

# A spike as a piece of exploratory work; a force, latency, current or voltage spike is a
# signal, and `Spike(..)` / `::Spike` are code.
report "spike (exploratory work)" < <(
    scan_match '(\b[A-Za-z/]+(::| ))?\b[Ss]pike\b.?' \
        | grep -vE ':[^:]*((force|latency|current|voltage) [Ss]pike|::Spike|Spike[({,]$)' \
            || true
)

# Work sessions ("Session 2", "sessions 1-3"). A control session in code would read
# `session_id`, not "session 2".
report "work session" < <(scan '\b[Ss]essions? [0-9]+([–-][0-9]+)?\b')

# Paths outside the repository and the project's working notes.
report "path outside the repository" < <(scan '\.\./shared/|/work/|BUILD-NOTES|CONVENTIONS')

# A helper as a worker ("the helper measured ..."); helper functions, threads and
# MakeHuman's helper geometry are code and data.
report "helper (worker)" < <(
    scan_match '\b(a|an|the|another|our|this|that|each|every|one) helpers?\b( [a-z]+)?' -i \
        | grep -viE ':[^:]*helpers? (functions?|threads?|geometry|vectors?|methods?|types?|modules?|crates?|binar(y|ies)|scripts?)$' \
            || true
)

if [ "$hits" -gt 0 ]; then
    echo "product-text: $hits line(s) speak of the work rather than the product (see .ci/product-text.sh)" >&2
    exit 1
fi
echo "product-text: ${#files[@]} files clean"
