"""
Parse the text of a JSON or YAML document, and find where a node of it stands.

YAML is read with ``yaml.safe_load``'s rules, plus YAML 1.2 exponent floats such as ``1e-3``
(which YAML 1.1 reads as strings); duplicate keys are errors in both languages.
"""

import json
import re
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import yaml

__all__ = ['DocumentSyntaxError', 'load_text', 'yaml_line']


class DocumentSyntaxError(ValueError):
    """A document that cannot be parsed, with the 1-based line and column when known."""

    def __init__(self, problem: str, line: Optional[int] = None,
                 column: Optional[int] = None) -> None:
        super().__init__(problem)
        self.problem = problem
        self.line = line
        self.column = column


_BaseYamlLoader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


class _YamlLoader(_BaseYamlLoader):
    """Safe YAML loader that rejects duplicate keys and reads ``1e-3`` as a float."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> Dict:
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                continue  # the base class reports unhashable keys
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    'while constructing a mapping', node.start_mark,
                    f'duplicate key {key!r} (first at line {seen[key].line + 1})',
                    key_node.start_mark)
            seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


# YAML 1.1 (and so PyYAML) needs a dot and a signed exponent: '1e-3' and '1.5e3' would be
# strings.  Read them as floats, as YAML 1.2 and JSON do.
_YamlLoader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$'),
    list('-+0123456789.'))


def _json_object(pairs: List[Tuple[str, Any]]) -> Dict[str, Any]:
    result: Dict[str, Any] = {}
    for key, value in pairs:
        if key in result:
            raise ValueError(f'duplicate key {key!r}')
        result[key] = value
    return result


def load_text(text: str, as_json: bool) -> Any:
    """
    Parse a JSON or YAML document.

    Parameters
    ----------
    text : str
        The document.
    as_json : bool
        Read it as JSON (else YAML, with the rules of this module's docstring).

    Returns
    -------
    Any
        The parsed document.

    Raises
    ------
    DocumentSyntaxError
        The text is not a document of that language, or repeats a key.

    """
    if as_json:
        try:
            return json.loads(text, object_pairs_hook=_json_object)
        except json.JSONDecodeError as exc:
            raise DocumentSyntaxError(f'JSON syntax error: {exc.msg}', exc.lineno,
                                      exc.colno) from None
        except ValueError as exc:  # duplicate key, from _json_object
            raise DocumentSyntaxError(f'JSON error: {exc}') from None
    try:
        return yaml.load(text, Loader=_YamlLoader)  # noqa: S506 (a safe loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = exc.problem or exc.context or 'invalid document'
        if exc.context and exc.problem:
            problem = f'{exc.problem} ({exc.context})'
        kind = ('YAML error' if isinstance(exc, yaml.constructor.ConstructorError)
                else 'YAML syntax error')
        line = column = None
        if mark is not None:
            line, column = mark.line + 1, mark.column + 1
        raise DocumentSyntaxError(f'{kind}: {problem}', line, column) from None
    except yaml.YAMLError as exc:
        raise DocumentSyntaxError(f'YAML error: {exc}') from None


def yaml_line(text: str, path: Sequence[Union[str, int]]) -> Optional[int]:
    """Return the 1-based line of the node at ``path`` in a YAML document, if found."""
    try:
        node = yaml.compose(text, Loader=_BaseYamlLoader)
    except yaml.YAMLError:
        return None
    line = None
    for step in path:
        if isinstance(node, yaml.MappingNode):
            for key_node, value_node in node.value:
                if isinstance(key_node, yaml.ScalarNode) and key_node.value == str(step):
                    line = key_node.start_mark.line + 1
                    node = value_node
                    break
            else:
                return line
        elif isinstance(node, yaml.SequenceNode) and isinstance(step, int):
            if not 0 <= step < len(node.value):
                return line
            node = node.value[step]
            line = node.start_mark.line + 1
        else:
            return line
    return line
